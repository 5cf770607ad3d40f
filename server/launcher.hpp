// Launchers: what starts `dem run` for the executor (server/executor.hpp). The
// executor owns the queue, the run folder, the NDJSON ingest and the verdict
// (succeeded, failed, canceled, queued again); a launcher only starts an attempt,
// stops it, tells whether it is alive, and says whether its attempts outlive the
// server (then a restarted server re-attaches to them).
//
// - local (local_launcher.cpp): child processes of dem-server, --workers at once;
//   they die with the server, which runs them again from their checkpoints.
// - slurm (slurm_launcher.cpp): one sbatch job per attempt; Slurm queues and runs
//   them on its nodes, and they go on while the server is down.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "config.hpp"

namespace tube::server {

// One start of the engine for a run.
struct Attempt {
  std::string run_id;
  int number = 1;  // the run's attempts so far, this one included
  int threads = 1;
  bool resume = false;            // `dem run --resume`: continue from dir/checkpoint
  std::filesystem::path dir;      // the run folder: spec.json, log, checkpoint, result.h5
  std::vector<std::string> argv;  // `dem run ...`, the engine's absolute path first
};

// Where an attempt stands.
struct AttemptState {
  enum class Phase { queued, running, ended };
  Phase phase = Phase::running;
  // queued: why it waits (Slurm's reason: Priority, Resources, ...). ended: the
  // launcher's account of the end ("Slurm job 12: TIMEOUT"), or "".
  std::string reason;
  // ended: the engine's exit code (128 + signal when a signal ended it); nullopt
  // when nobody saw it end (a killed job, a vanished node).
  std::optional<std::int64_t> exit_status;
  std::string how;  // ended: "exited with code 1 (the run failed)", "was killed by signal 9 (SIGKILL, Killed)", ...
  // ended: by the system around the engine (node failure, preemption, time limit,
  // a kill), not by the engine itself: the run is resumed from its checkpoint.
  bool interrupted = false;
};

// A launcher could not start an attempt. transient: it may work later (the
// scheduler is unreachable), so the run stays queued; else the run fails.
struct LaunchError : std::runtime_error {
  LaunchError(const std::string& what, bool transient_) : std::runtime_error(what), transient(transient_) {}
  bool transient;
};

class Launcher {
 public:
  virtual ~Launcher() = default;
  virtual std::string name() const = 0;
  // Attempts it runs at once; 0 = any number (the scheduler queues them).
  virtual int capacity() const = 0;
  // True when attempts outlive the server: a restart re-attaches to them (adopt).
  virtual bool reattaches() const = 0;
  // The seconds between poll() calls that are worth their cost (local: none).
  virtual double poll_interval() const { return 0; }

  // Starts the attempt (its folder holds spec.json and log) and returns its handle:
  // a process id, a job id. Throws LaunchError.
  virtual std::string start(const Attempt& a) = 0;
  // A restarted server follows an attempt its predecessor started.
  virtual void adopt(const std::string& handle, const Attempt& a) { (void)handle, (void)a; }
  // The engine's NDJSON: a pipe to read (>= 0), or else the file output_file() that
  // grows while it runs.
  virtual int output_fd(const std::string& handle) const { return (void)handle, -1; }
  virtual std::filesystem::path output_file(const Attempt& a) const { return (void)a, std::filesystem::path(); }
  // Where each attempt stands, in the order of `handles` (one squeue for all).
  virtual std::vector<AttemptState> poll(const std::vector<std::string>& handles) = 0;
  // soft: SIGTERM, the engine writes its checkpoint and exits; hard: ends it now.
  virtual void stop(const std::string& handle, bool hard) = 0;
  // The attempt has ended and its output has been read: let go of it.
  virtual void forget(const std::string& handle) { (void)handle; }
  // Attempts alive in the launcher's world, as (run id, handle): a restarted server
  // ends those of runs it does not follow (a job submitted just before a crash).
  virtual std::vector<std::pair<std::string, std::string>> live_attempts() { return {}; }
};

// The launcher of --launcher (local or slurm); throws std::runtime_error when a
// Slurm launcher cannot reach its commands.
std::unique_ptr<Launcher> make_launcher(const ServerConfig& cfg);

// Run folder files. `text` to `path` atomically (io/atomic_file.hpp); the message of
// a failure names the file, not its folder.
void write_file_atomic(const std::filesystem::path& path, const std::string& text);
// The last lines of a run's log written since byte `from`: why an attempt failed,
// in the engine's own words.
std::string log_tail(const std::filesystem::path& log, std::uintmax_t from, std::size_t max_bytes = 3000);

// How the engine ended, as the end of a sentence about it ("the engine ..."):
// "exited with code 3 (invalid spec)", "stopped on SIGTERM (exit code 143)", "was
// killed by signal 9 (SIGKILL, Killed)". The codes are the engine CLI's (README).
std::string describe_exit_code(std::int64_t code);
std::string describe_wait_status(int status);
// The exit code, or 128 + the signal, of a waitpid status.
std::int64_t wait_status_code(int status);

}  // namespace tube::server
