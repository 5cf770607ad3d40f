// The contract of schemas/quantities.json: the unit and a one-line description of
// every history column and summary field, compiled into the binaries
// (schemas/quantities.cmake writes the tables). The engine labels its history
// columns from it (observe/history.cpp, scene/*.cpp), the server puts the units in
// CSV headers and the JSON history and serves the file at GET /quantities.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace tube {

struct Quantity {
  const char* name;         // column or field name; a pattern: "wall_<name>_fx"
  const char* unit;         // SI unit, "-" dimensionless; nullptr: not a number
  const char* description;  // one line
  const char* group;        // summary: "result", "run" or "internal"; history: ""
};

// The tables, in the file's order (generated).
const std::vector<Quantity>& quantities_history();
const std::vector<Quantity>& quantities_history_patterns();
const std::vector<Quantity>& quantities_summary();
// The file itself (GET /quantities).
const std::string& quantities_json();

// The entry of a history column (the patterns too: "<name>" stands for one or
// more characters, "<i>" for one or more digits), or nullptr.
const Quantity* history_quantity(std::string_view column);
// The entry of a summary field, or nullptr.
const Quantity* summary_quantity(std::string_view field);
// The unit of a history column; throws std::logic_error naming the column when
// the contract has no entry for it (a column must be added to quantities.json
// before the engine can write it).
std::string history_unit(std::string_view column);

}  // namespace tube
