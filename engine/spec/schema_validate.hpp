// Validation of a run spec against its kind's bundled JSON Schema with valijson,
// and the translation of valijson's results into SpecIssues a person can act on
// (internal to tube_spec).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spec/spec_error.hpp"

namespace tube::spec_detail {

// Every schema violation of `doc`, each at the JSON pointer of the offending value:
// for a missing or unknown key, the pointer of that key ("/bodies/0/position").
// The summaries valijson adds for every failing parent are dropped, so each
// problem is reported once, at its deepest location. `kind` must be available
// (find_kind_schema() not null).
std::vector<SpecIssue> validate_against_schema(const std::string& kind,
                                               const nlohmann::json& doc);

}  // namespace tube::spec_detail
