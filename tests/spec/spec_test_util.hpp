// Helpers shared by the run-spec tests (tests/spec/*_test.cpp).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "spec/parse.hpp"

namespace tube::spec_test {

inline const std::filesystem::path kExamples =
    std::filesystem::path(TUBE_SOURCE_DIR) / "schemas/examples";

inline std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot open " << path;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The SpecError that parsing `text` throws (a test failure when it does not).
inline std::optional<SpecError> error_of(const std::string& text) {
  try {
    parse_spec(text);
  } catch (const SpecError& e) {
    return e;
  }
  ADD_FAILURE() << "no SpecError for " << text;
  return std::nullopt;
}

inline std::optional<SpecError> error_of(const nlohmann::json& doc) { return error_of(doc.dump()); }

// True when some issue sits exactly at `pointer` and its message contains `words`.
inline bool has_issue(const std::optional<SpecError>& e, const std::string& pointer,
                      const std::string& words = "") {
  if (!e) return false;
  for (const SpecIssue& issue : e->issues()) {
    if (issue.pointer == pointer && issue.message.find(words) != std::string::npos) return true;
  }
  return false;
}

inline std::string dump(const std::optional<SpecError>& e) { return e ? e->what() : "(no error)"; }

}  // namespace tube::spec_test

#define EXPECT_ISSUE(error, pointer, words) \
  EXPECT_TRUE(::tube::spec_test::has_issue(error, pointer, words)) << ::tube::spec_test::dump(error)
