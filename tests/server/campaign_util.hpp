// Helpers for the campaign tests (server_campaign*_test.cpp) against a real dem-server
// (server_util.hpp): tiny specs to sweep, submitting a campaign, waiting for it to end.
#pragma once

#include <chrono>
#include <string>
#include <thread>

#include "server_util.hpp"

namespace tube::server_test {

// Two or three shells falling in a 4 cm mould for 0.2 s of simulated time: about a
// second each; random orientations, so that seeds give different packings.
inline json tiny_deposition() {
  json d = deposition_spec();
  d["deposition"]["orientations"] = "random";
  d["deposition"]["max_time"] = 0.2;
  return d;
}

// tiny_deposition() with its shells horizontal and 0.3 s of simulated time.
inline json tiny_horizontal_deposition() {
  json d = tiny_deposition();
  d["deposition"]["orientations"] = "horizontal";
  d["deposition"]["max_time"] = 0.3;
  return d;
}

// The tiny depositions stop at their max_time before they come to rest: their
// oedometers accept that (the campaign keeps accept_unsettled in each member's sample).
inline json then_oedometer() {
  return {{"kind", "oedometer"},
          {"threads", 1},
          {"oedometer", {{"plate_velocity", 0.5}, {"max_strain", 0.05}, {"sample", {{"accept_unsettled", true}}}}},
          {"output", {{"history_every", 2e-4}}}};
}

// The campaign's id (empty with a test failure when not 201).
inline std::string submit_campaign(httplib::Client& c, const json& body) { return post_created(c, "/campaigns", body); }

// The JSON of GET `path` (null when it is not JSON).
inline json get(httplib::Client& c, const std::string& path) { return body_json(c.Get(path.c_str())); }

// Polls GET /campaigns/{id} until every member has ended.
inline json wait_campaign(httplib::Client& c, const std::string& id, std::chrono::seconds timeout = 240s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  json k;
  while (std::chrono::steady_clock::now() < end) {
    k = get(c, "/campaigns/" + id);
    if (k.is_object() && k["finished"] == k["members_total"]) return k;
    std::this_thread::sleep_for(100ms);
  }
  ADD_FAILURE() << "campaign " << id << " did not end; last: " << k.dump(2);
  return k;
}

// The first 422 error whose pointer is `pointer`, or null.
inline json error_at(const json& problem, const std::string& pointer) {
  if (problem.is_object() && problem["errors"].is_array())
    for (const auto& e : problem["errors"])
      if (e["pointer"] == pointer) return e;
  return nullptr;
}

}  // namespace tube::server_test
