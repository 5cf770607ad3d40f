// Parsing and validation of run specs (DESIGN.md section 4).
//
// parse_spec() is the only way from JSON to a RunSpec: (1) JSON syntax, (2) the
// run kind, then the document against the kind's JSON Schema (schemas/, embedded in
// the binary), (3) the schema's defaults applied (the schemas are the single source
// of defaults), (4) the checks a schema cannot express (unit quaternions and
// normals, unique wall names, face and cluster indices in range, each body in at
// most one cluster and no driven one, feasible box and shell geometry, a radial
// run's orientation and travel, finite numbers), (5) the RunSpec filled, with
// `resolved` holding the document with every default applied (output.history_every
// too, whose default depends on the kind). Every problem found is reported at once,
// each with the JSON pointer (RFC 6901) of the offending value.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spec/spec.hpp"
#include "spec/spec_error.hpp"

namespace tube {

// Throws SpecError with syntax() == true and one issue at pointer "" (its message
// gives the line and column) when the text is not JSON; otherwise as below.
RunSpec parse_spec(const std::string& json_text);
// Same; only here so that a string literal is not ambiguous between the overloads.
RunSpec parse_spec(const char* json_text);
// Throws SpecError (syntax() == false) with every issue found, sorted by pointer.
RunSpec parse_spec(const nlohmann::json& doc);

// The JSON Schema of a run kind, self-contained (shared definitions inlined): what
// the server serves at /schemas/{kind}. Throws std::out_of_range for a kind that is
// unknown or not available in this engine version.
const std::string& schema_text(const std::string& kind);

// The run kinds this engine version parses and runs (each has a schema_text()).
std::vector<std::string> run_kinds();

// The issues as the REST API's `errors` member: [{"pointer": ..., "message": ...}].
nlohmann::json issues_to_json(const std::vector<SpecIssue>& issues);

}  // namespace tube
