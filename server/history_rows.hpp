// A run's history as the store keeps it (DESIGN.md section 7): one row a JSON array of
// the run's columns, in the order of its history_columns.
#pragma once

#include <string>
#include <vector>

namespace tube::server {

// Splits a stored history row ("[1,0.5,null]") into its value texts.
std::vector<std::string> split_row(const std::string& data);

// The contract history columns of DESIGN.md section 7 for a run kind.
std::vector<std::string> contract_columns(const std::string& kind);

}  // namespace tube::server
