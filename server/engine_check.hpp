// The engine's own checks at submit (issue 17, item 4): `dem validate` on the
// spec the child would get builds what is cheap to build (a scene's bodies and
// walls, a radial shell between its plates, a deposition's grid in its mould, an
// oedometer's sample file) and so finds what the schema cannot: bodies that
// overlap at the start, a dt above the stability estimate, a mould too narrow for
// one shell, a sample file that does not fit the spec. Those were a 201 and then a
// run failed with exit 3; now they are the submission's 422, with the engine's
// pointers and words. The child is bounded in time; when it cannot run or does not
// finish, the submission goes on unchecked (the run would report it) and the
// server's log says so.
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace tube::server {

struct EngineCheck {
  bool ran = false;                // the engine answered (valid or not)
  bool valid = false;
  nlohmann::json errors;           // [{pointer, message}] when not valid
  std::optional<long long> bodies; // "dem: valid; N bodies" (kinds it builds)
  std::string note;                // why it did not run, for the log
};

// Runs `engine validate` on `spec_json` (written to a file in `tmp_dir`), at most
// `timeout_s` seconds. In the engine's messages, the spec file's path is replaced
// by "the spec" and `sample_file` by `sample_name`.
EngineCheck engine_validate(const std::string& engine, const std::string& tmp_dir, const std::string& spec_json,
                            double timeout_s, const std::string& sample_file = "",
                            const std::string& sample_name = "");

}  // namespace tube::server
