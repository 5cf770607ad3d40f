// The Slurm launcher (--launcher slurm): each attempt of a run is one sbatch job,
// `dem run` on one node with --cpus-per-task = the run's threads, its NDJSON
// stdout in <rundir>/attempt-<n>.ndjson and its stderr appended to <rundir>/log
// (the run folders are on a filesystem the nodes share, and `dem` is at the same
// path on every node). The batch script (batch_script()) passes SIGTERM on to the
// engine, so that it writes its checkpoint, and writes the engine's exit status to
// <rundir>/attempt-<n>.exit: with or without Slurm's accounting (sacct), the server
// learns how the engine ended.
//
// Where a job stands comes from one `squeue -t all` for every job the server
// follows; a job that has left squeue is looked up with sacct when the cluster
// keeps accounting, else told by its exit file. A job that Slurm ends for a node
// failure, preemption or its time limit, or that is killed, is `interrupted`: the
// executor submits the run again to resume from its checkpoint (up to
// --max-attempts). Jobs are submitted --no-requeue: Slurm never reruns the script
// itself (it would start the attempt over without --resume).
#pragma once

#include <chrono>
#include <map>

#include "command.hpp"
#include "launcher.hpp"

namespace tube::server {

class SlurmLauncher : public Launcher {
 public:
  // Throws std::runtime_error when sbatch or squeue cannot be run.
  explicit SlurmLauncher(const ServerConfig& cfg);
  std::string name() const override { return "slurm"; }
  int capacity() const override { return 0; }
  bool reattaches() const override { return true; }
  double poll_interval() const override { return poll_s_; }
  std::string start(const Attempt& a) override;
  void adopt(const std::string& handle, const Attempt& a) override;
  std::filesystem::path output_file(const Attempt& a) const override;
  std::vector<AttemptState> poll(const std::vector<std::string>& handles) override;
  void stop(const std::string& handle, bool hard) override;
  void forget(const std::string& handle) override { jobs_.erase(handle); }
  std::vector<std::pair<std::string, std::string>> live_attempts() override;

  // The sbatch command line of an attempt (the script path last).
  std::vector<std::string> sbatch_args(const Attempt& a, const std::filesystem::path& script) const;

 private:
  struct Job {
    Attempt attempt;
    AttemptState::Phase last = AttemptState::Phase::queued;
    std::optional<std::chrono::steady_clock::time_point> gone_since;  // Slurm says it has ended
  };
  AttemptState ended_state(const std::string& handle, Job& job, const std::string& slurm_state,
                           const std::string& slurm_reason);
  CommandResult slurm(const std::vector<std::string>& args) const;

  ServerConfig cfg_;
  double poll_s_;
  std::map<std::string, Job> jobs_;
  bool sacct_usable_ = true;  // until sacct says the cluster keeps no accounting
  std::chrono::steady_clock::time_point last_warning_{};
};

// The batch script of an attempt: runs the engine in the background and waits for
// it, passes SIGTERM/SIGINT on to it (the engine also dies with the script:
// setpriv --pdeathsig), and writes the engine's exit status to exit_file
// (a temporary name, then renamed).
std::string batch_script(const Attempt& a, const std::filesystem::path& exit_file);

// One line of `squeue -o '%i|%T|%r'`.
struct SqueueRow {
  std::string job, state, reason;
};
std::vector<SqueueRow> parse_squeue(const std::string& out);

// Slurm's job states, by what they mean for the run.
bool slurm_state_pending(const std::string& state);   // PENDING, CONFIGURING, REQUEUED, ...
bool slurm_state_finished(const std::string& state);  // COMPLETED, FAILED, CANCELLED, TIMEOUT, ...

// How an ended job's attempt stands: exit_status is the engine's (from the exit
// file, or sacct), nullopt when nobody saw it; `interrupted` when the system ended
// it (NODE_FAIL, PREEMPTED, TIMEOUT, BOOT_FAIL, DEADLINE, no exit status, or a
// SIGTERM/SIGKILL/SIGINT from outside) rather than the engine (its own exit code,
// a crash, OUT_OF_MEMORY).
AttemptState slurm_end(const std::string& job, const std::string& state, const std::string& reason,
                       std::optional<std::int64_t> exit_status);

}  // namespace tube::server
