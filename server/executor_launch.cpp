// Starting an attempt (server/executor.hpp): a run claimed from the queue, its folder
// prepared (spec.json, the log's header, a fresh start or --resume from the
// checkpoint), `dem run` started through the launcher, and its output's ingest.
#include "executor.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "run_checkpoint.hpp"

namespace tube::server {

namespace fs = std::filesystem;

Attempt Executor::make_attempt(const RunRecord& rec, bool resume) const {
  Attempt a;
  a.run_id = rec.id;
  a.number = rec.attempts;
  a.threads = rec.threads;
  a.resume = resume;
  a.dir = run_dir(rec.id);
  // Paths relative to the run folder, the engine's working directory (local: set in
  // the child; Slurm: sbatch --chdir): what the engine says about its files (the
  // log, its errors) names no server path, and a sample given by run id is read
  // from ../<id>/result.h5.
  a.argv = {engine_, "run", "spec.json", "--out", ".", "--runs-dir", "..",
            "--run-id", rec.id, "--threads", std::to_string(rec.threads),
            "--checkpoint-every", std::to_string(cfg_.checkpoint_every)};
  if (resume) a.argv.push_back("--resume");
  return a;
}

std::unique_ptr<NdjsonIngest> Executor::make_ingest(const std::string& id, std::vector<std::string> columns,
                                                    bool truncate, std::int64_t offset, bool track) {
  NdjsonIngest::Options o;
  o.columns = std::move(columns);
  o.truncate_at_first_record = truncate;
  o.start_offset = offset;
  o.track_offset = track;
  o.batch_rows = cfg_.batch_rows;
  o.batch_seconds = cfg_.batch_seconds;
  o.on_checkpoint = [dir = fs::path(run_dir(id))] { commit_checkpoint(dir); };
  return std::make_unique<NdjsonIngest>(
      std::move(o), [this, id](const RunBatch& b) { store_.apply_batch(id, b); },
      [this, id](const std::string& event, const std::string& data) { hub_.publish(id, event, data); });
}

void Executor::launch_new() {
  const int cap = launcher_->capacity();
  // Slurm takes any number, but each sbatch takes a moment: a few per round, so
  // that the running runs' output is read in between.
  for (int round = 0; round < 16; ++round) {
    if (Clock::now() < launch_pause_until_) return;
    Active* a = nullptr;
    {
      std::lock_guard lock(m_);
      if (stopping_) return;
      if (cap > 0 && static_cast<int>(active_.size()) >= cap) return;
      std::optional<RunRecord> rec;
      try {
        rec = launcher_->reattaches() ? store_.claim_next_unsubmitted() : store_.claim_next_queued(now_rfc3339());
      } catch (const std::exception& e) {
        std::cerr << "dem-server: cannot read the queue: " << e.what() << "\n";
      }
      if (!rec) return;
      auto act = std::make_unique<Active>();
      act->rec = *rec;
      a = act.get();
      active_[rec->id] = std::move(act);
    }
    try {
      launch(*a);
    } catch (const LaunchError& e) {
      const std::string id = a->rec.id;
      if (e.transient) {
        // The scheduler cannot be reached now: the run waits, this start not counted.
        store_.uncount_attempt(id);
        store_.mark_waiting(id, std::string("not submitted yet (") + e.what() + "); retrying");
        launch_pause_until_ = Clock::now() + std::chrono::seconds(30);
        std::cerr << "dem-server: run " << id << ": " << e.what() << "; retrying in 30 s\n";
        erase(id);
        return;
      }
      store_.finish(id, "failed", std::nullopt, std::string("dem-server could not run it: ") + e.what(), std::nullopt,
                    now_rfc3339());
      publish_state(id, "failed");
      erase(id);
    } catch (const std::exception& e) {
      // Whatever went wrong, the run must not stay `running`.
      const std::string id = a->rec.id;
      try {
        store_.finish(id, "failed", std::nullopt, std::string("dem-server could not run it: ") + e.what(),
                      std::nullopt, now_rfc3339());
        publish_state(id, "failed");
      } catch (const std::exception& e2) {
        std::cerr << "dem-server: run " << id << ": " << e.what() << "; then " << e2.what() << "\n";
      }
      erase(id);
    }
  }
}

void Executor::launch(Active& a) {
  const RunRecord& rec = a.rec;
  const fs::path dir = run_dir(rec.id);
  fs::create_directories(dir);
  write_file_atomic(dir / "spec.json", rec.engine_spec);
  const bool resume = rec.resume && resumable_checkpoint(dir);
  if (!resume) {
    // A fresh start: nothing of an earlier attempt may mix into this one.
    std::error_code ec;
    fs::remove(dir / "checkpoint", ec);
    fs::remove(dir / "checkpoint.committed", ec);
    fs::remove(dir / "result.h5", ec);
    if (rec.resume) store_.reset_outputs(rec.id);
  }
  a.attempt = make_attempt(rec, resume);
  const bool slurm = launcher_->reattaches();
  const fs::path log_path = dir / "log";
  std::ofstream(dir / kCommitMarker).flush();
  {
    const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (log_fd < 0) throw std::runtime_error(std::string("cannot open the run's log: ") + std::strerror(errno));
    std::error_code ec;
    a.log_start = fs::file_size(log_path, ec);
    const std::string head = "--- dem-server " + now_rfc3339() + ": attempt " + std::to_string(rec.attempts) +
                             (resume ? ", resuming from the checkpoint" : "") + ", " + std::to_string(rec.threads) +
                             " thread(s)" + (slurm ? ", submitted to Slurm" : "") + "\n";
    if (::write(log_fd, head.data(), head.size()) < 0) {
      // The log is informative only; the run goes on without its header.
    }
    ::close(log_fd);
  }
  a.ingest = make_ingest(rec.id,
                         resume ? nlohmann::json::parse(rec.history_columns).get<std::vector<std::string>>()
                                : std::vector<std::string>{},
                         resume, 0, slurm);
  const std::string handle = launcher_->start(a.attempt);
  try {
    if (slurm) store_.set_slurm_job(rec.id, handle);
    else if (rec.launcher != launcher_->name()) store_.set_launcher(rec.id, launcher_->name());
  } catch (...) {
    // The run is failed by the caller: its attempt must not go on unattended (a
    // child blocked on a pipe nobody reads, a job nobody follows).
    launcher_->stop(handle, true);
    for (int k = 0; !slurm && k < 500 && launcher_->poll({handle}).at(0).phase != AttemptState::Phase::ended; ++k)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    launcher_->forget(handle);
    throw;
  }
  if (slurm) {
    a.file = launcher_->output_file(a.attempt);
    a.reason = "submitted";
    std::lock_guard lock(m_);
    a.handle = handle;
    a.phase = AttemptState::Phase::queued;
  } else {
    a.fd = launcher_->output_fd(handle);
    std::lock_guard lock(m_);
    a.handle = handle;
    a.phase = AttemptState::Phase::running;
    a.ran = true;
  }
  if (slurm)
    publish_state(rec.id, "queued", nlohmann::json({{"queue_reason", a.reason}, {"slurm_job_id", handle}}).dump());
  else
    publish_state(rec.id, "running");
}

}  // namespace tube::server
