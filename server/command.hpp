// Running a short-lived program (sbatch, squeue, scancel, ...) from the server:
// argv exactly as given (no shell), stdin from /dev/null, stdout and stderr
// captured, a time limit after which it is killed. The child starts with the
// default signal mask and dispositions, whatever the server's threads block.
#pragma once

#include <string>
#include <vector>

namespace tube::server {

struct CommandResult {
  int exit_code = -1;     // its exit code; 128 + signal when killed; -1 when it could not start
  bool timed_out = false;
  std::string out, err;
  bool ok() const { return exit_code == 0 && !timed_out; }
  // "sbatch: error: ..." or "exit code 1", for messages.
  std::string describe() const;
};

// Runs argv[0] (looked up in PATH when it has no slash). Never throws for the
// program's failure: that is in the result.
CommandResult run_command(const std::vector<std::string>& argv, double timeout_seconds);

}  // namespace tube::server
