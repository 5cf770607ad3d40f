// Helpers for tests that run the real `dem` binary as a child process, the way the
// server and batch schedulers do: no shell, stdout and stderr captured into files in
// a fresh temporary directory, the exit code taken from waitpid.
#pragma once

#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "io/result_file.hpp"
#include "temp_dir.hpp"

extern char** environ;

namespace tube::cli_test {

namespace fs = std::filesystem;

// The built binary and the spec folders (compile definitions from tests/CMakeLists.txt).
inline fs::path dem_binary() { return fs::path(TUBE_BIN_DIR) / "dem"; }
inline fs::path example_spec(const std::string& name) {
  return fs::path(TUBE_SOURCE_DIR) / "schemas/examples" / name;
}
inline fs::path test_spec(const std::string& name) {
  return fs::path(TUBE_SOURCE_DIR) / "tests/integration/specs" / name;
}

using test::read_text;
using test::TempDir;

// Writes `spec` as JSON to dir/name and returns the path.
inline fs::path write_spec(const TempDir& dir, const std::string& name, const nlohmann::json& spec) {
  const fs::path p = dir / name;
  std::ofstream(p) << spec.dump();
  return p;
}

struct CliResult {
  int exit_code = -1;  // the child's exit status; 128 + signal when it was killed
  std::string out;     // everything it wrote on stdout
  std::string err;     // everything it wrote on stderr
  // For failure messages: the whole exchange.
  std::string describe() const {
    return "exit code " + std::to_string(exit_code) + "\n--- stdout ---\n" +
           (out.size() > 4000 ? out.substr(0, 2000) + "\n[...]\n" + out.substr(out.size() - 2000) : out) +
           "\n--- stderr ---\n" + err;
  }
};

// Runs `dem args...` with stdout/stderr redirected to files in `dir` (and stdin from
// `stdin_file`, or /dev/null). Each call uses new capture files.
inline CliResult run_dem(const std::vector<std::string>& args, const TempDir& dir,
                         const fs::path& stdin_file = "/dev/null") {
  static int counter = 0;
  const int n = ++counter;
  const std::string out_path = (dir / ("dem_" + std::to_string(n) + ".stdout")).string();
  const std::string err_path = (dir / ("dem_" + std::to_string(n) + ".stderr")).string();
  const std::string bin = dem_binary().string();

  std::vector<std::string> argv_s{bin};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, stdin_file.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, bin.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  CliResult r;
  if (rc != 0) {
    ADD_FAILURE() << "cannot start " << bin << ": " << strerror(rc);
    return r;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) r.exit_code = WEXITSTATUS(status);
  else if (WIFSIGNALED(status)) r.exit_code = 128 + WTERMSIG(status);
  r.out = read_text(out_path);
  r.err = read_text(err_path);
  return r;
}

// The NDJSON records of a run's stdout; a line that does not parse, is not an
// object or has no string "type" is a test failure (and is skipped).
inline std::vector<nlohmann::json> ndjson_records(const std::string& out) {
  std::vector<nlohmann::json> records;
  std::istringstream in(out);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(line);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "stdout line " << number << " is not JSON (" << e.what() << "): " << line;
      continue;
    }
    if (!j.is_object() || !j.contains("type") || !j["type"].is_string()) {
      ADD_FAILURE() << "stdout line " << number << " is not an object with a \"type\": " << line;
      continue;
    }
    records.push_back(std::move(j));
  }
  return records;
}

inline std::vector<nlohmann::json> of_type(const std::vector<nlohmann::json>& records,
                                           const std::string& type) {
  std::vector<nlohmann::json> r;
  for (const nlohmann::json& j : records)
    if (j["type"] == type) r.push_back(j);
  return r;
}

// Exit codes of `dem` (engine/scene/cli.hpp).
inline constexpr int kOk = 0, kFailed = 1, kUsage = 2, kInvalid = 3;

inline const std::vector<std::string> kContractColumns = {
    "step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
    "clusters_broken_fraction", "fragments"};

// The column `name` of a reader's history (a test failure, and empty, when absent).
inline std::vector<double> column(const ResultReader& r, const std::string& name) {
  const auto names = r.history_names();
  if (std::find(names.begin(), names.end(), name) == names.end()) {
    ADD_FAILURE() << "no history column '" << name << "' in " << r.path();
    return {};
  }
  return r.history_column(name);
}

inline bool contains(const std::string& text, const std::string& words) {
  return text.find(words) != std::string::npos;
}

}  // namespace tube::cli_test
