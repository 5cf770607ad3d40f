#include "engine_check.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "command.hpp"
#include "ids.hpp"

namespace tube::server {

namespace fs = std::filesystem;

namespace {

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  if (from.empty()) return;
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
}

}  // namespace

EngineCheck engine_validate(const std::string& engine, const std::string& tmp_dir, const std::string& spec_json,
                            double timeout_s, const std::string& sample_file, const std::string& sample_name) {
  EngineCheck out;
  std::error_code ec;
  fs::create_directories(tmp_dir, ec);
  const fs::path spec = fs::path(tmp_dir) / ("check-" + new_run_id() + ".json");
  {
    std::ofstream f(spec);
    f << spec_json;
    if (!f) {
      out.note = "cannot write " + spec.string();
      return out;
    }
  }
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove(p, e);
    }
  } cleanup{spec};

  // The child starts with no signal blocked and the default dispositions (the
  // server's threads block and ignore some): run_command's (command.hpp).
  const CommandResult r = run_command({engine, "validate", spec.string()}, timeout_s);
  if (r.timed_out) {
    out.note = "the engine's check took longer than " + std::to_string(static_cast<int>(timeout_s)) + " s";
    return out;
  }
  if (r.exit_code < 0) {
    out.note = "cannot start " + engine + ": " + r.err;
    return out;
  }
  if (r.exit_code != 0 && r.exit_code != 3) {
    out.note = "the engine's check ended with exit code " + std::to_string(r.exit_code);
    return out;
  }
  const std::string& so = r.out;
  const std::string& se = r.err;
  const int exit_code = r.exit_code;
  out.ran = true;
  out.valid = exit_code == 0;
  if (!out.valid) {
    // stdout: {"valid": false, "syntax_error": ..., "errors": [...]}
    const nlohmann::json j = nlohmann::json::parse(so, nullptr, false);
    if (!j.is_object() || !j.contains("errors") || !j["errors"].is_array()) {
      out.ran = false;
      out.note = "the engine's check did not say why the spec is invalid";
      return out;
    }
    out.errors = nlohmann::json::array();
    for (const auto& e : j["errors"]) {
      std::string m = e.value("message", std::string());
      replace_all(m, spec.string(), "the spec");
      replace_all(m, sample_file, sample_name);
      out.errors.push_back({{"pointer", e.value("pointer", std::string())}, {"message", m}});
    }
    return out;
  }
  const std::string tag = "dem: valid; ";
  if (const auto at = se.find(tag); at != std::string::npos) {
    const long long n = std::atoll(se.c_str() + at + tag.size());
    if (n > 0) out.bodies = n;
  }
  return out;
}

}  // namespace tube::server
