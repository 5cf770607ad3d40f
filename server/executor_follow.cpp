// Following the attempts that run (server/executor.hpp): their output read (a pipe, or
// a file that grows), their states polled, cancel escalated from SIGTERM to a hard stop,
// and each ended attempt made succeeded, canceled, failed or queued again.
#include "executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "run_checkpoint.hpp"

namespace tube::server {

namespace fs = std::filesystem;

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
