#include "executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "local_launcher.hpp"

namespace tube::server {

namespace fs = std::filesystem;

namespace {

// The checkpoint a resume may start from. The engine writes `checkpoint` before it
// prints the line that says so, and the rows before that line may not be stored
// yet: a server killed in between would resume past rows it never stored (a gap in
// the history). So the executor keeps a second name, `checkpoint.committed`, linked
// to the checkpoint once the rows before it are committed, and a resume starts from
// that one. Run folders of servers before this scheme (no marker file) resume from
// `checkpoint` as they always did. Returns whether a checkpoint to resume from is
// there (as `checkpoint`).
constexpr const char* kCommitMarker = "checkpoints-committed";
bool resumable_checkpoint(const fs::path& dir) {
  std::error_code ec;
  const fs::path ckpt = dir / "checkpoint", committed = dir / "checkpoint.committed";
  if (fs::exists(committed, ec)) {
    // `checkpoint` becomes the committed file (both names, one file: asking again
    // gives the same answer).
    if (!fs::equivalent(committed, ckpt, ec)) {
      const fs::path tmp = dir / "checkpoint.resume.tmp";
      fs::remove(tmp, ec);
      fs::create_hard_link(committed, tmp, ec);
      if (!ec) fs::rename(tmp, ckpt, ec);
    }
    return !ec;
  }
  if (fs::exists(dir / kCommitMarker, ec)) {
    fs::remove(dir / "checkpoint", ec);  // never committed: its rows may be missing
    return false;
  }
  return fs::exists(dir / "checkpoint", ec);
}

// The engine's current checkpoint is the one to resume from (its rows are stored).
void commit_checkpoint(const fs::path& dir) {
  const fs::path tmp = dir / "checkpoint.committed.tmp";
  std::error_code ec;
  fs::remove(tmp, ec);
  fs::create_hard_link(dir / "checkpoint", tmp, ec);  // the same file: the engine renames a new one over its name
  if (!ec) fs::rename(tmp, dir / "checkpoint.committed", ec);
}

}  // namespace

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

void Executor::wait_for_output(int timeout_ms) {
  std::vector<pollfd> fds = {{wake_fd_, POLLIN, 0}};
  for (const auto& [id, a] : active_)
    if (a->fd >= 0 && !a->eof) fds.push_back({a->fd, POLLIN, 0});
  if (::poll(fds.data(), fds.size(), timeout_ms) > 0 && (fds[0].revents & POLLIN)) {
    std::uint64_t n = 0;
    if (::read(wake_fd_, &n, sizeof n) < 0) {
      // EAGAIN: someone else drained it.
    }
  }
}

void Executor::read_output(Active& a, std::size_t max_bytes) {
  if (!a.ingest) return;
  char chunk[65536];
  std::size_t total = 0;
  if (a.fd >= 0) {
    while (!a.eof && total < max_bytes) {
      const ssize_t n = ::read(a.fd, chunk, sizeof chunk);
      if (n > 0) {
        a.ingest->feed(std::string_view(chunk, static_cast<std::size_t>(n)));
        total += static_cast<std::size_t>(n);
      } else if (n == 0) {
        a.eof = true;  // the child closed stdout (it exited)
      } else if (errno == EINTR) {
        continue;
      } else {
        if (errno != EAGAIN) a.eof = true;
        break;
      }
    }
  } else if (!a.file.empty()) {
    // Opened afresh each time: on a shared filesystem, open is when another node's
    // writes become visible (close-to-open consistency).
    const int fd = ::open(a.file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return;  // not started yet
    struct stat st {};
    if (::fstat(fd, &st) == 0 && st.st_size < a.file_pos)
      std::cerr << "dem-server: run " << a.rec.id << ": " << a.file << " shrank (" << st.st_size << " < "
                << a.file_pos << " bytes): the rows stored stay, the file is not read again\n";
    while (total < max_bytes) {
      const ssize_t n = ::pread(fd, chunk, sizeof chunk, a.file_pos);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      a.ingest->feed(std::string_view(chunk, static_cast<std::size_t>(n)));
      a.file_pos += n;
      total += static_cast<std::size_t>(n);
    }
    ::close(fd);
  }
}

void Executor::poll_states() {
  const double every = launcher_->poll_interval();
  next_poll_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(every));
  std::vector<std::string> ids, handles;
  for (const auto& [id, a] : active_)
    if (!a->handle.empty()) ids.push_back(id), handles.push_back(a->handle);
  if (handles.empty()) return;
  const std::vector<AttemptState> states = launcher_->poll(handles);
  // Queue reasons change for many runs at once (a node drained, a job ended): one
  // transaction for them all, so that submissions do not wait behind 200 commits.
  std::vector<std::pair<std::string, std::string>> waiting;
  for (std::size_t k = 0; k < ids.size() && k < states.size(); ++k) {
    Active& a = *active_.at(ids[k]);
    const AttemptState& st = states[k];
    if (st.phase == AttemptState::Phase::queued &&
        (a.phase != AttemptState::Phase::queued || (!st.reason.empty() && st.reason != a.reason))) {
      if (!st.reason.empty()) a.reason = st.reason;
      waiting.emplace_back(ids[k], a.reason);
    }
  }
  try {
    store_.mark_waiting(waiting);
  } catch (const std::exception& e) {
    std::cerr << "dem-server: cannot store the queue reasons: " << e.what() << "\n";
    waiting.clear();
  }
  for (const auto& [id, reason] : waiting) {
    {
      std::lock_guard lock(m_);
      active_.at(id)->phase = AttemptState::Phase::queued;
    }
    publish_state(id, "queued", nlohmann::json({{"queue_reason", reason}}).dump());
  }
  for (std::size_t k = 0; k < ids.size() && k < states.size(); ++k) {
    Active& a = *active_.at(ids[k]);
    const AttemptState& st = states[k];
    try {
      if (st.phase == AttemptState::Phase::ended) {
        if (!a.ran && st.exit_status) {
          // It ran and ended between two polls (a short job): it did start.
          store_.mark_running(a.rec.id, now_rfc3339());
          std::lock_guard lock(m_);
          a.ran = true;
        }
        finish_attempt(a, st);
        erase(ids[k]);
      } else if (st.phase == AttemptState::Phase::running && a.phase != AttemptState::Phase::running) {
        mark_started(a);
      }
    } catch (const std::exception& e) {
      std::cerr << "dem-server: run " << ids[k] << ": " << e.what() << "\n";
    }
  }
}

void Executor::mark_started(Active& a) {
  store_.mark_running(a.rec.id, now_rfc3339());
  {
    std::lock_guard lock(m_);
    a.phase = AttemptState::Phase::running;
    a.ran = true;
  }
  publish_state(a.rec.id, "running");
}

void Executor::escalate(Active& a, bool stopping) {
  if (a.handle.empty()) return;
  bool cancel = false;
  {
    std::lock_guard lock(m_);
    cancel = a.cancel;
  }
  if (!cancel && !stopping) return;
  if (!a.term_sent) {
    launcher_->stop(a.handle, false);
    a.term_sent = true;
    a.term_time = Clock::now();
    next_poll_ = Clock::now() + std::chrono::milliseconds(300);
  } else if (!a.kill_sent && Clock::now() - a.term_time > std::chrono::duration<double>(cfg_.cancel_grace)) {
    launcher_->stop(a.handle, true);
    a.kill_sent = true;
    next_poll_ = Clock::now() + std::chrono::milliseconds(300);
  }
}

void Executor::finish_attempt(Active& a, const AttemptState& st) {
  const RunRecord& rec = a.rec;
  const fs::path dir = run_dir(rec.id);
  read_output(a, std::size_t(1) << 40);
  a.ingest->finish();
  launcher_->forget(a.handle);
  bool cancel = false, stopping = false;
  {
    std::lock_guard lock(m_);
    cancel = a.cancel || rec.cancel_requested;
    stopping = stopping_;
  }
  const std::string now = now_rfc3339();
  const std::optional<std::string>& summary = a.ingest->summary();
  const std::optional<std::string>& error_message = a.ingest->error_message();
  const std::string how = st.how + (st.how.empty() || st.reason.empty() ? "" : "; ") + st.reason;
  const bool ok = st.exit_status && *st.exit_status == 0 && summary && fs::exists(dir / "result.h5");
  if (ok) {
    // The engine removed its checkpoint; the second name goes too.
    std::error_code ec;
    fs::remove(dir / "checkpoint.committed", ec);
    store_.finish(rec.id, "succeeded", summary, std::nullopt, 0, now);
    publish_state(rec.id, "succeeded");
  } else if (cancel) {
    std::string why;
    if (a.ran) {
      why = "canceled while running: the engine " + (st.how.empty() ? std::string("ended") : st.how);
      if (a.kill_sent) {
        std::ostringstream grace;
        grace << cfg_.cancel_grace;
        why += ", after it did not stop within --cancel-grace " + grace.str() + " s of its SIGTERM";
      }
      if (!st.reason.empty()) why += "; " + st.reason;
      if (fs::exists(dir / "checkpoint")) why += "; its checkpoint is kept";
    } else {
      why = "canceled before it started" + (how.empty() ? std::string() : " (" + how + ")");
    }
    store_.finish(rec.id, "canceled", std::nullopt, why, st.exit_status, now);
    publish_state(rec.id, "canceled");
  } else if (stopping && !launcher_->reattaches()) {
    // The server is stopping: the run is not the run's fault. Queued again, to resume
    // from its checkpoint when there is one; this start is not counted.
    const bool has_ckpt = fs::exists(dir / "checkpoint.committed");
    store_.requeue(rec.id, has_ckpt,
                   has_ckpt ? "the server stopped; it resumes from its checkpoint at the next start"
                            : "the server stopped before its first checkpoint; it starts again at the next start");
    store_.uncount_attempt(rec.id);
    publish_state(rec.id, "queued");
  } else if (st.interrupted && rec.attempts < cfg_.max_attempts) {
    // Ended by the system around the engine (a node failure, a preemption, the time
    // limit, a kill): the run goes on from its checkpoint in a new attempt (the last
    // one whose rows are stored).
    const bool has_ckpt = resumable_checkpoint(dir);
    const std::string note = how + "; " +
                             (has_ckpt ? std::string("resumed from its checkpoint")
                                       : std::string("started again (it had no checkpoint yet)"));
    store_.requeue(rec.id, has_ckpt, note);
    std::cerr << "dem-server: run " << rec.id << ": " << note << "\n";
    publish_state(rec.id, "queued");
  } else {
    const std::string ended = "the engine " + (st.how.empty() ? std::string("ended with no exit status") : st.how);
    std::string why = error_message ? *error_message + " (" + ended + ")" : ended;
    if (st.exit_status && *st.exit_status == 0) why = "the engine exited 0 without a summary or result.h5";
    if (!st.reason.empty()) why += "; " + st.reason;
    if (st.interrupted)
      why += "; interrupted " + std::to_string(rec.attempts) + " times (--max-attempts " +
             std::to_string(cfg_.max_attempts) + "), not started again";
    const std::string tail = log_tail(dir / "log", a.log_start);
    if (!tail.empty()) why += "\n--- log tail ---\n" + tail;
    store_.finish(rec.id, "failed", summary, why, st.exit_status, now);
    publish_state(rec.id, "failed");
  }
}

}  // namespace tube::server
