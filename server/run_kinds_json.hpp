// GET /run-kinds: the engine's run-kind table (spec/run_kinds.hpp) as JSON, each
// kind with its history columns and their units (schemas/quantities.json), so that
// a client (the web page) knows a run's columns before its first row and keeps no
// list of its own.
#pragma once

#include <string>

namespace tube::server {

// {"run_kinds": [{"kind", "schema", "makes_sample", "takes_sample",
//   "history_columns": [{"name", "unit", "description"}],
//   "history_column_patterns": [{"name", "unit", "description"}]}]}: the kinds this
// engine runs, in alphabetical order; the columns in the order the engine writes them.
const std::string& run_kinds_json();

}  // namespace tube::server
