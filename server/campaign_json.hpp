// A campaign as JSON (GET /campaigns, GET /campaigns/{id}, server/campaigns.hpp): its
// state and progress in the runs' words, its members; and what a member run keeps of
// its campaign (runs.campaign_member), read back.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "store.hpp"

namespace tube::server {

// The `campaign` member of a run's JSON (GET /runs/{id}): {"id", "stage", "index",
// "point", "seed"}.
nlohmann::json campaign_of_run(const std::string& campaign_id, const std::optional<std::string>& member);

namespace campaign {

// `text` parsed, or `fallback` when it is not JSON.
nlohmann::json parse_or(const std::string& text, nlohmann::json fallback);

// A member run's {"stage", "index", "point", "seed"} (an empty object for a run of no
// campaign), and its stage: "base" or "then".
nlohmann::json member_of(const RunRecord& r);
std::string stage_of(const RunRecord& r);

// The first line of a run's error ("" for none).
std::string first_line(const std::optional<std::string>& text);

// The campaign's JSON: id, state, counts per state, progress, links; with `full`, its
// request and one entry per member too.
nlohmann::json campaign_json(const CampaignRecord& c, const std::vector<RunRecord>& members, bool full);

}  // namespace campaign
}  // namespace tube::server
