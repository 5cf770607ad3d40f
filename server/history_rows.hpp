// A run's history as the store keeps it (DESIGN.md section 7): one row a JSON array of
// the run's columns, in the order of its history_columns.
#pragma once

#include <string>
#include <vector>

namespace tube::server {

// Splits a stored history row ("[1,0.5,null]") into its value texts.
std::vector<std::string> split_row(const std::string& data);

// The history columns the engine writes for a run kind (spec/run_kinds.hpp), before
// a run has any: a scene's wall and body columns come with its first row. The
// common columns for a kind this engine does not know.
std::vector<std::string> kind_columns(const std::string& kind);

}  // namespace tube::server
