#pragma once
// demctl's command line: global options (anywhere on the line), one command, its
// positional arguments and options. Pure: no I/O, the environment comes in as a function.

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace tube::client {

// A command line that cannot be run (exit code 2, kExitUsage).
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Args {
  std::string server;  // --server, else $TUBE_SERVER, else http://127.0.0.1:8080
  std::string token;   // --token, else $TUBE_TOKEN, else none (no Authorization header)
  std::string cacert;  // --cacert, else $TUBE_CACERT: an https server's certificate or CA (PEM)
  // --retry-for, else $TUBE_RETRY_FOR, else 300: seconds in a row that `watch` and
  // `submit --wait` keep trying while the server is away (a restart) before exit 7.
  double retry_for = 300;
  bool help = false;     // --help / -h / `demctl help`
  bool version = false;  // --version
  std::string command;   // "" with --help or --version alone
  std::vector<std::string> positional;
  std::map<std::string, std::string> values;  // options with a value, by long name: "--state" -> "running"
  std::set<std::string> flags;                // options without one: "--wait"

  bool flag(const std::string& name) const { return flags.count(name) != 0; }
  std::optional<std::string> value(const std::string& name) const;
};

using Getenv = std::function<const char*(const char*)>;

// Parses argv without the program name. `--name=value` and `--name value` are the same;
// `--` ends the options. Throws UsageError naming the problem: an unknown command or
// option, an option the command does not take, a missing or extra argument, a bad
// --state or --limit value. The URL itself is checked later (parse_server_url).
Args parse_args(const std::vector<std::string>& argv, const Getenv& getenv);

// The states of DESIGN.md section 6 and which of them are final.
bool is_run_state(const std::string& s);
bool is_final_state(const std::string& s);

// `demctl --help`: commands, options, environment and exit codes.
extern const char* const kHelp;

}  // namespace tube::client
