// Errors found while parsing or validating a run spec. Each names the JSON
// pointer (RFC 6901) of the offending value, "" for the document itself.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace tube {

struct SpecIssue {
  std::string pointer;  // e.g. "/bodies/3/position"
  std::string message;  // e.g. "must be an array of 3 numbers"
};

class SpecError : public std::runtime_error {
 public:
  // syntax = true when the text is not JSON at all (HTTP 400); false for a JSON
  // document that is not a valid spec (HTTP 422).
  SpecError(std::vector<SpecIssue> issues, bool syntax = false);
  const std::vector<SpecIssue>& issues() const { return issues_; }
  bool syntax() const { return syntax_; }

 private:
  std::vector<SpecIssue> issues_;
  bool syntax_;
};

}  // namespace tube
