// The local launcher (--launcher local, the default): each attempt is a child
// process of dem-server in its own process group, with its own OMP_NUM_THREADS,
// stderr appended to <rundir>/log and its NDJSON stdout on a pipe. Children die
// with the server (PR_SET_PDEATHSIG); a restarted server kills any survivor
// (kill_local_survivor) before it runs the run again from its checkpoint.
#pragma once

#include <sys/types.h>

#include <map>

#include "launcher.hpp"

namespace tube::server {

class LocalLauncher : public Launcher {
 public:
  explicit LocalLauncher(int workers) : workers_(workers) {}
  ~LocalLauncher() override;
  std::string name() const override { return "local"; }
  int capacity() const override { return workers_; }
  bool reattaches() const override { return false; }
  std::string start(const Attempt& a) override;
  int output_fd(const std::string& handle) const override;
  std::vector<AttemptState> poll(const std::vector<std::string>& handles) override;
  void stop(const std::string& handle, bool hard) override;
  void forget(const std::string& handle) override;

 private:
  struct Child {
    pid_t pid = -1;
    int out_fd = -1;
    std::filesystem::path dir;
    std::optional<int> status;  // waitpid's, once reaped
  };
  int workers_;
  std::map<std::string, Child> children_;
};

// A child of an earlier server that is still alive (it missed its death signal, or
// is finishing it) would write the same run folder as a new attempt: its process
// group is killed and waited for. Its pid (dir/child.pid) is trusted only when that
// process is the engine working on this folder.
void kill_local_survivor(const std::filesystem::path& dir);

}  // namespace tube::server
