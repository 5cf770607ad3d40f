#include "executor.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <set>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "local_launcher.hpp"
#include "run_checkpoint.hpp"

namespace tube::server {

namespace fs = std::filesystem;

Executor::Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path)
    : Executor(store, hub, cfg, std::move(engine_path), make_launcher(cfg)) {}

Executor::Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path,
                   std::unique_ptr<Launcher> launcher)
    : store_(store), hub_(hub), cfg_(cfg), engine_(std::move(engine_path)), launcher_(std::move(launcher)) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw std::runtime_error(std::string("eventfd failed: ") + std::strerror(errno));
}

Executor::~Executor() {
  stop();
  ::close(wake_fd_);
}

std::string Executor::runs_root() const {
  return cfg_.run_dir.empty() ? (fs::path(cfg_.data_dir) / "runs").string() : cfg_.run_dir;
}

std::string Executor::run_dir(const std::string& id) const { return (fs::path(runs_root()) / id).string(); }

void Executor::publish_state(const std::string& id, const std::string& state, const std::string& extra) {
  nlohmann::json j = {{"id", id}, {"state", state}};
  if (!extra.empty()) j.update(nlohmann::json::parse(extra));
  hub_.publish(id, "state", j.dump(), is_final_state(state));
}

void Executor::recover() {
  std::set<std::string> followed;
  const std::vector<RunRecord> with_jobs = store_.runs_with_slurm_jobs();
  if (!launcher_->reattaches()) {
    if (!with_jobs.empty())
      throw std::runtime_error(std::to_string(with_jobs.size()) + " run(s) are held by Slurm jobs (run " +
                               with_jobs.front().id + ": job " + *with_jobs.front().slurm_job_id +
                               "); start dem-server with --launcher slurm to follow them");
  } else {
    for (const RunRecord& rec : with_jobs) {
      adopt(rec);
      followed.insert(rec.id);
    }
    // A job submitted just before a crash, whose id never reached the store, would
    // write a run folder beside the run's next job: end it.
    for (const auto& [run, handle] : launcher_->live_attempts()) {
      const auto it = active_.find(run);
      if (it != active_.end() && it->second->handle == handle) continue;
      if (!looks_like_run_id(run) || !store_.get_run(run)) continue;  // not one of this server's runs
      std::cerr << "dem-server: run " << run << ": canceling " << launcher_->name() << " job " << handle
                << ", which this server does not follow (submitted before a crash)\n";
      launcher_->stop(handle, true);
    }
  }
  for (const std::string& id : store_.ids_in_state("running")) {
    if (followed.count(id)) continue;
    const fs::path dir = run_dir(id);
    kill_local_survivor(dir);
    const auto rec = store_.get_run(id);
    if (!rec) continue;
    const std::string now = now_rfc3339();
    if (fs::exists(dir / "result.h5") && rec->summary) {
      store_.finish(id, "succeeded", rec->summary, std::nullopt, 0, now);
      continue;
    }
    if (rec->cancel_requested) {
      store_.finish(id, "canceled", std::nullopt, "canceled (the server stopped before the run did)", std::nullopt,
                    now);
      continue;
    }
    if (rec->attempts >= cfg_.max_attempts) {
      store_.finish(id, "failed", std::nullopt,
                    "the run was interrupted " + std::to_string(rec->attempts) +
                        " times (the server stopped or crashed while it ran); not started again",
                    std::nullopt, now);
      continue;
    }
    const bool resume = resumable_checkpoint(dir);
    store_.requeue(id, resume,
                   resume ? "interrupted by a server crash; resumed from its checkpoint"
                          : "interrupted by a server crash before its first checkpoint; started again");
  }
}

void Executor::adopt(const RunRecord& rec) {
  auto a = std::make_unique<Active>();
  a->rec = rec;
  a->attempt = make_attempt(rec, rec.resume);
  a->handle = *rec.slurm_job_id;
  a->phase = rec.state == "running" ? AttemptState::Phase::running : AttemptState::Phase::queued;
  a->ran = rec.state == "running";
  a->reason = rec.queue_reason.value_or("");
  a->cancel = rec.cancel_requested;
  a->file = launcher_->output_file(a->attempt);
  a->file_pos = rec.output_offset;
  // The stored rows end where the stored offset does; a resumed attempt whose first
  // record is not stored yet still has its repeated records to drop.
  a->ingest = make_ingest(rec.id, nlohmann::json::parse(rec.history_columns).get<std::vector<std::string>>(),
                          rec.resume && rec.output_records == 0, rec.output_offset, true);
  launcher_->adopt(a->handle, a->attempt);
  std::cerr << "dem-server: run " << rec.id << ": re-attached to " << launcher_->name() << " job " << a->handle
            << " (" << rec.state << ", " << rec.output_offset << " bytes of its output stored)\n";
  active_[rec.id] = std::move(a);
}

void Executor::start() {
  std::lock_guard lock(m_);
  stopping_ = false;
  if (!thread_.joinable()) thread_ = std::thread([this] { loop(); });
}

void Executor::notify() {
  const std::uint64_t one = 1;
  if (::write(wake_fd_, &one, sizeof one) < 0) {
    // Full counter: the loop is being woken anyway.
  }
}

int Executor::running() {
  std::lock_guard lock(m_);
  int n = 0;
  for (const auto& [id, a] : active_) n += a->phase == AttemptState::Phase::running ? 1 : 0;
  return n;
}

CancelResult Executor::cancel(const std::string& id) {
  std::lock_guard lock(m_);
  // Under m_: the loop claims a run and registers it in active_ in one critical
  // section, so a run is either still queued in the store or visible here.
  auto it = active_.find(id);
  if (it != active_.end()) {
    it->second->cancel = true;
    // Kept with the run: a server that dies before the run has stopped does not
    // start it again (local), or goes on canceling its job (Slurm).
    store_.request_cancel(id);
    notify();
    return CancelResult::canceling;
  }
  if (store_.cancel_if_queued(id, now_rfc3339(), "canceled before it started")) {
    publish_state(id, "canceled");
    return CancelResult::canceled;
  }
  const auto rec = store_.get_run(id);
  if (!rec) return CancelResult::not_found;
  return CancelResult::already_finished;
}

void Executor::stop() {
  {
    std::lock_guard lock(m_);
    stopping_ = true;
  }
  notify();
  if (thread_.joinable()) thread_.join();
}

void Executor::erase(const std::string& id) {
  std::lock_guard lock(m_);
  active_.erase(id);
}

void Executor::loop() {
  for (;;) {
    bool stopping = false;
    {
      std::lock_guard lock(m_);
      stopping = stopping_;
    }
    if (stopping && launcher_->reattaches()) {
      // The jobs go on without us: store what has been read, the next server reads on.
      for (auto& [id, a] : active_) {
        try {
          read_output(*a, std::size_t(1) << 30);
          a->ingest->flush();
        } catch (const std::exception& e) {
          std::cerr << "dem-server: run " << id << ": " << e.what() << "\n";
        }
      }
      return;
    }
    if (stopping && active_.empty()) return;
    if (!stopping) launch_new();
    // An engine that has closed its stdout is about to be reaped: look again soon.
    bool ending = false;
    for (const auto& [id, a] : active_) ending = ending || (a->fd >= 0 && a->eof);
    wait_for_output(active_.empty() ? 2000 : ending ? 20 : 200);
    for (auto& [id, a] : active_) {
      try {
        const std::int64_t before = a->file_pos;
        read_output(*a, std::size_t(1) << 20);
        // A job whose output grows has started, whatever the last poll said: its
        // rows must not be stored while the run still says queued.
        if (a->file_pos > before && a->phase != AttemptState::Phase::running) mark_started(*a);
        a->ingest->tick();
      } catch (const std::exception& e) {
        std::cerr << "dem-server: run " << id << ": cannot store its output: " << e.what() << "\n";
      }
    }
    if (Clock::now() >= next_poll_) poll_states();
    for (auto& [id, a] : active_) escalate(*a, stopping);
  }
}

}  // namespace tube::server
