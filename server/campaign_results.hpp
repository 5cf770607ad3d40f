// What a campaign's members measured, over the members (server/campaigns.hpp): the
// table (one row per member, GET /campaigns/{id}/table), the statistics per stage and
// parameter point (/stats) and the members' curves on one grid (/history).
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "store.hpp"

namespace tube::server::campaign {

// One row per member: id, stage, kind, state, seed, each varied parameter, sample_run
// (two stages), error, then the summary's scalar fields in the engine's order.
struct Table {
  std::vector<std::string> columns;
  std::vector<std::vector<nlohmann::ordered_json>> rows;
};
Table member_table(const CampaignRecord& c, const std::vector<RunRecord>& members);

// The columns `pick` (indices into t.columns) as {"columns", "rows"}, and as CSV (a
// header line, then one line per row; an empty cell for null).
nlohmann::ordered_json table_json(const Table& t, const std::vector<std::size_t>& pick);
std::string table_csv(const Table& t, const std::vector<std::size_t>& pick);

// Per stage and parameter point, over the succeeded members: count, mean, sample
// standard deviation, min, max of each numeric summary field; the other members counted.
nlohmann::ordered_json stats_json(const CampaignRecord& c, const std::vector<RunRecord>& members);

// GET /campaigns/{id}/history: `column` against `x` for the succeeded members of
// `stage` (whose runs are of `kind`), on `points` grid points.
struct HistoryQuery {
  std::string stage, kind, x, column;
  int points = 101;
};
// 400 (HttpError) when x or column is not a history column of the stage. Reads the
// members' rows from `store`.
nlohmann::ordered_json history_json(const CampaignRecord& c, const std::vector<RunRecord>& members,
                                    const HistoryQuery& q, Store& store);

}  // namespace tube::server::campaign
