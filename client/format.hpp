#pragma once
// What demctl prints: the run table, timestamps, the --columns list. Pure functions.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace tube::client {

// The runs of a GET /runs answer: a bare array, or an object with "runs" or "items".
// Throws std::runtime_error on anything else.
std::vector<nlohmann::json> runs_of_list(const nlohmann::json& answer);
// The page token for the next page ("next_page_token" or "next"), "" on the last page.
std::string next_page_token(const nlohmann::json& answer);

// The `list` table: ID, KIND, STATE, PROGRESS, CREATED, columns padded to their widest
// cell, one run per line, a header line first. Missing fields print as "-".
std::string runs_table(const std::vector<nlohmann::json>& runs);

// A timestamp as the server sent it: strings as they are; numbers as seconds since the
// epoch (UTC, "2026-11-01T12:00:00Z"); null or missing as "-".
std::string format_time(const nlohmann::json& t);
// A progress fraction as "42.0%" ("-" when not a number).
std::string format_percent(const nlohmann::json& fraction);

// --columns "a,b": the names, spaces around each trimmed. Throws UsageError on an empty
// list or name, a repeated name, or a character outside [A-Za-z0-9_].
std::vector<std::string> parse_columns(const std::string& list);

// The state, progress and error of a run object (GET /runs/{id} or an event's data).
struct RunStatus {
  std::string state;        // "" when absent
  double progress = -1;     // < 0 when absent
  std::string error;        // the run's error message, "" when none
};
RunStatus status_of(const nlohmann::json& run);

}  // namespace tube::client
