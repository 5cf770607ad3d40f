#pragma once
// demctl's campaign commands (issue 18): `campaign submit FILE [--wait]`, `campaign list`,
// `campaign show ID`, `campaign table ID [--csv] [--columns ...]`, `campaign stats ID
// [--json] [--fields ...]`, `campaign cancel ID`, `campaign delete ID`, over the same
// Transport as the run commands.

#include <nlohmann/json.hpp>
#include <string>

#include "args.hpp"
#include "commands.hpp"
#include "transport.hpp"

namespace tube::client {

// Runs a parsed `campaign ...` command; returns its exit code (problem.hpp).
int run_campaign_command(const Args& args, Transport& transport, Io& io);

// `campaign list`: ID, NAME, STATE, MEMBERS, DONE (finished / total), CREATED.
std::string campaigns_table(const nlohmann::json& answer);

// `campaign stats`: per group a line "STAGE POINT (n succeeded, ...)" and a table of
// FIELD, N, MEAN, SD, MIN, MAX (6 significant digits, "-" for null); `fields` (empty:
// all) picks the summary fields.
std::string stats_text(const nlohmann::json& stats, const std::vector<std::string>& fields);

}  // namespace tube::client
