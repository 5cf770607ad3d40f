// The steps of parse_spec() (parse.hpp), one file each: json_text.cpp (1),
// checks.cpp (4a, 4b), fill.cpp (5); parse.cpp runs them in order, with the kind
// (2) and the schema's defaults and validation (3) between. Internal to spec/.
#pragma once

#include <array>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "spec/spec.hpp"
#include "spec/spec_error.hpp"

namespace tube::spec_detail {

// Table 1 of the paper: mould diameter (m) and number of shells of samples 1..6.
inline constexpr std::array<std::pair<double, int>, 6> kPresets{{
    {0.35, 1926}, {0.35, 1579}, {0.35, 1105}, {0.35, 790}, {0.25, 1047}, {0.11, 203}}};

// A number in a message: 10 significant digits.
inline std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

// One issue, thrown at once: for the steps after which nothing more can be said.
[[noreturn]] inline void fail(std::string pointer, std::string message, bool syntax = false) {
  throw SpecError(std::vector<SpecIssue>{{std::move(pointer), std::move(message)}}, syntax);
}

// Step 1. The document of a JSON text; fail()s with syntax = true when it is not
// JSON, and at "" when it nests deeper than a spec may (kMaxDepth). A number that
// overflows a double becomes +-inf (step 4a reports it at its pointer).
nlohmann::json parse_json_text(std::string text);
// The same depth bound for a document built elsewhere (the server parses its
// request body itself).
void check_depth(const nlohmann::json& doc);

// Step 4a: every non-finite number and every integer above 2^63 - 1 below `value`
// (tokens: the pointer of `value`), one issue each.
void find_unrepresentable(const nlohmann::json& value, std::vector<std::string>& tokens,
                          std::vector<SpecIssue>& issues);
// Step 4b: the checks a schema cannot express, on the defaulted document
// (`resolved`) and, for what must have been given explicitly, the document as
// given. Defensive: they also run when the schema found problems.
void check_semantics(const nlohmann::json& resolved, const nlohmann::json& given,
                     std::vector<SpecIssue>& issues);

// Step 5: output.history_every when absent (its default depends on the kind and
// other values), and the RunSpec of a valid, complete document.
double default_history_every(const nlohmann::json& resolved);
RunSpec fill_run_spec(const nlohmann::json& resolved);

}  // namespace tube::spec_detail
