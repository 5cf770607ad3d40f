#include "spec/spec_error.hpp"

#include <utility>

#include <nlohmann/json.hpp>

namespace tube {

namespace {

// Issues are sent as JSON (REST `errors`, `dem validate`), and nlohmann refuses to
// serialise invalid UTF-8. A message can quote bytes the user sent (the parser's
// "last read: ..." of a malformed document, a key of a document built in C++), so
// invalid sequences are replaced by U+FFFD here, once for every producer.
std::string valid_utf8(const std::string& s) {
  const std::string quoted =
      nlohmann::json(s).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return nlohmann::json::parse(quoted).get<std::string>();
}

std::vector<SpecIssue> sanitised(std::vector<SpecIssue> issues) {
  for (SpecIssue& issue : issues) {
    issue.pointer = valid_utf8(issue.pointer);
    issue.message = valid_utf8(issue.message);
  }
  return issues;
}

// what(): every issue on its own line, so a log or a terminal shows them all,
// e.g. "invalid run spec (2 issues):\n  /contact/kn: must be > 0 (got -1)\n  ...".
std::string summary(const std::vector<SpecIssue>& issues, bool syntax) {
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on long
  // chains of std::string operator+ at -O3.
  std::string out = syntax ? "malformed JSON (" : "invalid run spec (";
  out += std::to_string(issues.size());
  out += issues.size() == 1 ? " issue):" : " issues):";
  for (const SpecIssue& issue : issues) {
    out += "\n  ";
    out += issue.pointer.empty() ? "(document)" : issue.pointer;
    out += ": ";
    out += issue.message;
  }
  return out;
}

}  // namespace

// (Sanitised twice, for what() and for issues(): the base is built first, and this
// only runs on the error path.)
SpecError::SpecError(std::vector<SpecIssue> issues, bool syntax)
    : std::runtime_error(summary(sanitised(issues), syntax)),
      issues_(sanitised(std::move(issues))),
      syntax_(syntax) {}

}  // namespace tube
