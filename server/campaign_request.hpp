// A campaign request (POST /campaigns, server/campaigns.hpp) read and checked, before
// any member is made: {name, base, vary: [{pointer, values}], seeds, then}. Every
// problem is a 422 error naming its pointer in the request; and the way back from a
// member spec's error pointer to the request's.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "problem.hpp"

namespace tube::server::campaign {

// One varied parameter: a pointer into the base spec and the values it takes.
struct Vary {
  std::string pointer;    // "" when it was not a pointer (the request is refused then)
  nlohmann::json values;  // a non-empty array
  std::size_t at = 0;     // its index in the request's vary list
};

// The request read: the members are the cartesian product of the vary lists (the last
// varying fastest) times the seeds, once per stage.
struct Plan {
  std::string name;
  nlohmann::json base, then;  // then: null without a second stage
  std::string base_kind, then_kind;
  std::vector<Vary> vary;
  std::vector<std::int64_t> seeds;  // empty: each member keeps the base's seed
  bool seeds_is_count = false;      // "seeds": N (the seeds 1..N)
  std::size_t points = 1;           // parameter points: the product of the value counts
  std::size_t per_stage() const { return points * std::max<std::size_t>(1, seeds.size()); }
  std::size_t members() const { return per_stage() * (then.is_null() ? 1 : 2); }
};

// The request as a Plan: 422 (HttpError) listing every problem found, with its pointer;
// past max_members members, a 422 that says so.
Plan parse_request(const nlohmann::json& doc, std::size_t max_members);

// {"pointer", "message"}: one entry of a 422's `errors`.
nlohmann::json error(const std::string& pointer, const std::string& message);

// At most this many errors are listed in one answer (the count says how many there are).
constexpr std::size_t kMaxErrors = 100;

// The 422 of `errors` ("<what>: N problem(s)"), the first kMaxErrors listed.
HttpError invalid(nlohmann::json errors, const std::string& what = "the campaign is not valid");

// A member's label from its parameter point (one value index per vary entry) and seed:
// "deposition/friction=0.04, seed=2".
std::string point_label(const Plan& p, const std::vector<std::size_t>& idx, std::optional<std::int64_t> seed);

// Maps a member spec's error pointer to the request: the varied value it came from,
// the seed, or the base (then) spec.
std::string request_pointer(const Plan& p, const std::string& stage, const std::string& spec_ptr,
                            const std::vector<std::size_t>& idx, std::size_t seed_index);

}  // namespace tube::server::campaign
