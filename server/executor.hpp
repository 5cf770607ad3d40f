// The executor: runs queued runs as `dem run` child processes (DESIGN.md section 1).
//
// --workers threads each take the oldest queued run, start the engine CLI in its own
// process group with its own OMP_NUM_THREADS, stderr to <rundir>/log, and read its
// NDJSON stdout into the store in batched transactions (every batch_seconds or
// batch_rows rows), publishing progress and state changes to the EventHub. A child
// that fails, crashes or is killed makes its run `failed` with the reason and the
// tail of its log; the server goes on. Cancel is SIGTERM to the group, then SIGKILL
// after the grace period. Children die with the server (PR_SET_PDEATHSIG) and a
// restarted server kills any survivor before it resumes the run (recover()).
#pragma once

#include <sys/types.h>

#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config.hpp"
#include "sse.hpp"
#include "store.hpp"

namespace tube::server {

enum class CancelResult { not_found, already_finished, canceled, canceling };

class Executor {
 public:
  Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path);
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;
  ~Executor();

  // At start, before start(): runs the previous server left `running` are queued
  // again (to resume from their checkpoint, or from the beginning without one), or
  // failed with the reason once they have been interrupted max_attempts times.
  void recover();
  void start();
  // A run was queued: wake a worker.
  void notify();
  CancelResult cancel(const std::string& id);
  // Graceful stop: no new run starts; running children get SIGTERM (SIGKILL after the
  // grace period) and their runs are queued again to resume at the next start.
  void stop();
  int running();

  std::string run_dir(const std::string& id) const;

 private:
  struct Active {
    pid_t pid = -1;
    bool cancel = false;
    // One SIGTERM per child, whoever asks (cancel, stop, the worker): a second one
    // could reach the engine after it has written its checkpoint and restored the
    // default action, and kill it with its exit status lost.
    bool term_sent = false;
    std::chrono::steady_clock::time_point term_time;  // when it was sent (the grace period)
  };
  // Sends the child its SIGTERM unless it had it; under m_.
  static void terminate(Active& a);
  void worker_loop();
  void execute(const RunRecord& rec);
  void publish_state(const std::string& id, const std::string& state, const std::string& extra_json = "");

  Store& store_;
  EventHub& hub_;
  ServerConfig cfg_;
  std::string engine_;
  std::mutex m_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::map<std::string, Active> active_;
  std::vector<std::thread> workers_;
};

}  // namespace tube::server
