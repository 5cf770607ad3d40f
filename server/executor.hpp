// The executor: runs queued runs through a launcher (server/launcher.hpp) and
// keeps the store up to date (DESIGN.md section 1).
//
// One thread takes the oldest queued runs while the launcher has room (local:
// --workers; Slurm: any number, Slurm queues them), prepares each run folder
// (spec.json, the log's header, a fresh start or --resume from the checkpoint),
// starts `dem run` through the launcher, feeds its NDJSON to an NdjsonIngest
// (server/ingest.hpp: batched transactions, the checkpoint line, a resumed
// attempt's repeated records) and publishes progress and state changes to the
// EventHub. When the launcher says an attempt has ended, the run becomes
// succeeded, failed (with the reason and the tail of its log), canceled, or
// queued again to resume from its checkpoint (a Slurm job ended by a node failure,
// preemption, time limit or kill, up to --max-attempts). Cancel is SIGTERM (the
// engine checkpoints), then a hard stop after --cancel-grace.
//
// Local children die with the server (PR_SET_PDEATHSIG, server/child_setup.hpp); a restarted server kills
// any survivor and queues their runs again to resume (recover()). Slurm jobs go on
// while the server is down: a restarted server re-attaches to them and reads their
// NDJSON files on from the stored offset, so no row is lost or stored twice.
//
// The class in three files: executor.cpp (start, stop, recover, cancel, the loop),
// executor_launch.cpp (claiming a run and starting its attempt), executor_follow.cpp
// (reading output, polling, escalating a cancel, ending an attempt); the checkpoint a
// resume starts from is run_checkpoint.hpp's.
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "config.hpp"
#include "ingest.hpp"
#include "launcher.hpp"
#include "sse.hpp"
#include "store.hpp"

namespace tube::server {

enum class CancelResult { not_found, already_finished, canceled, canceling };

class Executor {
 public:
  // The launcher of cfg.launcher (make_launcher: throws when Slurm's commands are missing).
  Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path);
  Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path,
           std::unique_ptr<Launcher> launcher);
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;
  ~Executor();

  // At start, before start(): runs the previous server left `running` are queued
  // again (to resume from their checkpoint, or from the beginning without one), or
  // failed with the reason once they have been interrupted max_attempts times. With
  // Slurm, runs whose jobs are still queued or running are re-attached instead, and
  // jobs of runs nobody follows are canceled. A local server refuses (throws) a store
  // whose runs Slurm jobs hold.
  void recover();
  void start();
  // A run was queued: wake the executor.
  void notify();
  CancelResult cancel(const std::string& id);
  // Graceful stop: no new run starts. Local children get SIGTERM (a hard kill after
  // the grace period) and their runs are queued again to resume at the next start;
  // Slurm jobs go on, and the next server re-attaches to them.
  void stop();
  // Attempts executing now (engine processes, Slurm jobs that have started).
  int running();

  // The folder of the run folders (--run-dir, or DATA/runs), and one run's folder.
  std::string runs_root() const;
  std::string run_dir(const std::string& id) const;
  std::string launcher_name() const { return launcher_->name(); }

 private:
  using Clock = std::chrono::steady_clock;
  struct Active {
    RunRecord rec;  // as claimed (this attempt counted)
    Attempt attempt;
    std::string handle;  // the launcher's (pid, job id); "" while it starts
    std::unique_ptr<NdjsonIngest> ingest;
    int fd = -1;  // the engine's stdout pipe (local)
    bool eof = false;
    std::filesystem::path file;  // or the NDJSON file that grows (Slurm)
    std::int64_t file_pos = 0;   // bytes of it read
    AttemptState::Phase phase = AttemptState::Phase::queued;
    std::string reason;  // queued: the launcher's reason
    bool ran = false;    // the engine has started
    bool cancel = false;
    // One SIGTERM per child, whoever asks (cancel, stop): only the executor's loop
    // signals (escalate()), once; a second one could reach the engine after it has
    // written its checkpoint and restored the default action, and kill it with its
    // exit status lost.
    bool term_sent = false, kill_sent = false;
    Clock::time_point term_time;
    std::uintmax_t log_start = 0;
  };
  void loop();
  void launch_new();
  void launch(Active& a);
  void adopt(const RunRecord& rec);
  Attempt make_attempt(const RunRecord& rec, bool resume) const;
  std::unique_ptr<NdjsonIngest> make_ingest(const std::string& id, std::vector<std::string> columns, bool truncate,
                                            std::int64_t offset, bool track);
  void wait_for_output(int timeout_ms);
  void read_output(Active& a, std::size_t max_bytes);
  void poll_states();
  void mark_started(Active& a);  // the attempt runs: the store, the phase, the event
  void escalate(Active& a, bool stopping);
  void finish_attempt(Active& a, const AttemptState& st);
  void erase(const std::string& id);
  void publish_state(const std::string& id, const std::string& state, const std::string& extra_json = "");

  Store& store_;
  EventHub& hub_;
  ServerConfig cfg_;
  std::string engine_;
  std::unique_ptr<Launcher> launcher_;
  std::mutex m_;  // active_'s membership, the cancel flags, phases, stopping_
  bool stopping_ = false;
  std::map<std::string, std::unique_ptr<Active>> active_;
  std::thread thread_;
  int wake_fd_ = -1;  // eventfd: notify() and stop() cut the loop's wait short
  Clock::time_point next_poll_{};
  Clock::time_point launch_pause_until_{};  // after a transient launch failure
};

}  // namespace tube::server
