#include "executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ids.hpp"
#include "ingest.hpp"

extern char** environ;

namespace tube::server {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// Writes `text` to `path` atomically (temporary name, fsync, rename).
void write_file_atomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(errno));
  std::size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::write(fd, text.data() + off, text.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      throw std::runtime_error("cannot write " + tmp.string() + ": " + std::strerror(errno));
    }
    off += static_cast<std::size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
  fs::rename(tmp, path);
}

// The last lines of the run's log written since byte `from`: the reason a child
// failed, in its own words.
std::string log_tail(const fs::path& log, std::uintmax_t from, std::size_t max_bytes = 3000) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(log, ec);
  if (ec || size <= from) return "";
  const std::uintmax_t start = std::max<std::uintmax_t>(from, size > max_bytes ? size - max_bytes : 0);
  std::ifstream in(log, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(start));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (start > from) {
    const auto nl = text.find('\n');
    if (nl != std::string::npos) text = "..." + text.substr(nl);
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text;
}

std::string describe_status(int status) {
  if (WIFEXITED(status)) return "exit code " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("killed by signal ") + std::to_string(WTERMSIG(status)) + " (" +
                                  strsignal(WTERMSIG(status)) + ")";
  return "status " + std::to_string(status);
}

std::int64_t status_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

// A child of an earlier server that is still alive (it missed its death signal, or
// is finishing it) would write the same run directory as the new child: kill its
// process group and wait until it is gone. The pid is only trusted when that process
// is the engine working on this directory.
void kill_survivor(const fs::path& dir) {
  std::ifstream pf(dir / "child.pid");
  pid_t pid = 0;
  if (!(pf >> pid) || pid <= 1) return;
  std::ifstream cf("/proc/" + std::to_string(pid) + "/cmdline", std::ios::binary);
  std::string cmd((std::istreambuf_iterator<char>(cf)), std::istreambuf_iterator<char>());
  if (cmd.find(dir.string()) == std::string::npos) return;
  ::kill(-pid, SIGKILL);
  ::kill(pid, SIGKILL);
  for (int k = 0; k < 200 && ::kill(pid, 0) == 0; ++k) {
    std::ifstream st("/proc/" + std::to_string(pid) + "/stat");
    std::string s((std::istreambuf_iterator<char>(st)), std::istreambuf_iterator<char>());
    const auto rp = s.rfind(')');
    if (rp != std::string::npos && rp + 2 < s.size() && s[rp + 2] == 'Z') break;  // a zombie: dead
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace

Executor::Executor(Store& store, EventHub& hub, const ServerConfig& cfg, std::string engine_path)
    : store_(store), hub_(hub), cfg_(cfg), engine_(std::move(engine_path)) {}

Executor::~Executor() { stop(); }

std::string Executor::run_dir(const std::string& id) const { return (fs::path(cfg_.data_dir) / "runs" / id).string(); }

void Executor::publish_state(const std::string& id, const std::string& state, const std::string& extra) {
  nlohmann::json j = {{"id", id}, {"state", state}};
  if (!extra.empty()) j.update(nlohmann::json::parse(extra));
  hub_.publish(id, "state", j.dump(), is_final_state(state));
}

void Executor::recover() {
  for (const std::string& id : store_.ids_in_state("running")) {
    const fs::path dir = run_dir(id);
    kill_survivor(dir);
    const auto rec = store_.get_run(id);
    if (!rec) continue;
    const std::string now = now_rfc3339();
    if (fs::exists(dir / "result.h5") && rec->summary) {
      store_.finish(id, "succeeded", rec->summary, std::nullopt, 0, now);
      continue;
    }
    if (rec->attempts >= cfg_.max_attempts) {
      store_.finish(id, "failed", std::nullopt,
                    "the run was interrupted " + std::to_string(rec->attempts) +
                        " times (the server stopped or crashed while it ran); not started again",
                    std::nullopt, now);
      continue;
    }
    const bool resume = fs::exists(dir / "checkpoint");
    store_.requeue(id, resume,
                   resume ? "interrupted by a server crash; resumed from its checkpoint"
                          : "interrupted by a server crash before its first checkpoint; started again");
  }
}

void Executor::start() {
  std::lock_guard lock(m_);
  stopping_ = false;
  for (int k = 0; k < cfg_.workers; ++k) workers_.emplace_back([this] { worker_loop(); });
}

void Executor::notify() { cv_.notify_all(); }

int Executor::running() {
  std::lock_guard lock(m_);
  return static_cast<int>(active_.size());
}

CancelResult Executor::cancel(const std::string& id) {
  std::lock_guard lock(m_);
  // Under m_: a worker claims a run and registers it in active_ in one critical
  // section, so a run is either still queued in the store or visible here.
  auto it = active_.find(id);
  if (it != active_.end()) {
    it->second.cancel = true;
    if (it->second.pid > 0) ::kill(-it->second.pid, SIGTERM);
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
  std::vector<std::thread> workers;
  {
    std::lock_guard lock(m_);
    stopping_ = true;
    for (auto& [id, a] : active_)
      if (a.pid > 0) ::kill(-a.pid, SIGTERM);
    workers.swap(workers_);
  }
  cv_.notify_all();
  for (auto& t : workers) t.join();
}

void Executor::worker_loop() {
  for (;;) {
    std::optional<RunRecord> rec;
    {
      std::unique_lock lock(m_);
      if (stopping_) return;
      try {
        rec = store_.claim_next_queued(now_rfc3339());
      } catch (const std::exception& e) {
        std::cerr << "dem-server: cannot read the queue: " << e.what() << "\n";
      }
      if (!rec) {
        // Woken by notify(); the timeout is only a safety net.
        cv_.wait_for(lock, std::chrono::seconds(2));
        continue;
      }
      active_[rec->id] = Active{};
    }
    try {
      execute(*rec);
    } catch (const std::exception& e) {
      // Whatever went wrong, the run must not stay `running`.
      try {
        store_.finish(rec->id, "failed", std::nullopt, std::string("dem-server could not run it: ") + e.what(),
                      std::nullopt, now_rfc3339());
        publish_state(rec->id, "failed");
      } catch (const std::exception& e2) {
        std::cerr << "dem-server: run " << rec->id << ": " << e.what() << "; then " << e2.what() << "\n";
      }
    }
    std::lock_guard lock(m_);
    active_.erase(rec->id);
  }
}

void Executor::execute(const RunRecord& rec) {
  const fs::path dir = run_dir(rec.id);
  fs::create_directories(dir);
  const fs::path spec_path = dir / "spec.json";
  const fs::path log_path = dir / "log";
  write_file_atomic(spec_path, rec.engine_spec);
  const bool resume = rec.resume && fs::exists(dir / "checkpoint");
  if (!resume) {
    // A fresh start: nothing of an earlier attempt may mix into this one.
    std::error_code ec;
    fs::remove(dir / "checkpoint", ec);
    fs::remove(dir / "result.h5", ec);
    if (rec.resume) store_.reset_outputs(rec.id);
  }

  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error("cannot open " + log_path.string() + ": " + std::strerror(errno));
  std::error_code ec;
  const std::uintmax_t log_start = fs::exists(log_path) ? fs::file_size(log_path, ec) : 0;
  {
    const std::string head = "--- dem-server " + now_rfc3339() + ": attempt " + std::to_string(rec.attempts) +
                             (resume ? ", resuming from the checkpoint" : "") + ", " +
                             std::to_string(rec.threads) + " thread(s)\n";
    if (::write(log_fd, head.data(), head.size()) < 0) {
      // The log is informative only; the run goes on without its header.
    }
  }

  // Everything the child needs is built before fork(): after it, only
  // async-signal-safe calls until exec.
  std::vector<std::string> args = {engine_, "run", spec_path.string(), "--out", dir.string(),
                                   "--run-id", rec.id, "--threads", std::to_string(rec.threads),
                                   "--checkpoint-every", std::to_string(cfg_.checkpoint_every)};
  if (resume) args.push_back("--resume");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "OMP_NUM_THREADS=", 16) != 0) env.emplace_back(*e);
  env.push_back("OMP_NUM_THREADS=" + std::to_string(rec.threads));
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);

  int out_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    ::close(log_fd);
    throw std::runtime_error(std::string("pipe failed: ") + std::strerror(errno));
  }
  const int devnull = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd), ::close(out_pipe[0]), ::close(out_pipe[1]), ::close(devnull);
    throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);  // its own group: cancel signals reach the whole run
    // Dies with the server's worker thread (it outlives the child by design); the
    // getppid check closes the race where the server died before prctl.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(devnull, 0);
    ::dup2(out_pipe[1], 1);
    ::dup2(log_fd, 2);
    ::execve(argv[0], argv.data(), envp.data());
    const char msg[] = "dem-server: cannot execute the engine binary\n";
    if (::write(2, msg, sizeof msg - 1) < 0) {
    }
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here: whichever runs first, the group exists before any kill
  ::close(out_pipe[1]);
  ::close(devnull);
  // Whatever ends this function early (an exception: the store failing, ...), the
  // child does not go on unattended, blocked on a pipe nobody reads: its group is
  // killed and reaped and the pipe closed.
  struct ChildGuard {
    pid_t pid;
    int fd;
    bool reaped = false;
    ~ChildGuard() {
      if (fd >= 0) ::close(fd);
      if (reaped) return;
      ::kill(-pid, SIGKILL);
      int st = 0;
      ::waitpid(pid, &st, 0);
    }
  } guard{pid, out_pipe[0]};
  ::close(log_fd);
  try {
    write_file_atomic(dir / "child.pid", std::to_string(pid) + "\n");
  } catch (...) {
  }
  bool cancel = false, stopping = false;
  {
    std::lock_guard lock(m_);
    active_[rec.id].pid = pid;
    cancel = active_[rec.id].cancel;
    stopping = stopping_;
  }
  if (cancel || stopping) ::kill(-pid, SIGTERM);
  publish_state(rec.id, "running");

  // --- reading the child's NDJSON (ingest.hpp) ---
  std::vector<std::string> cols;
  for (const auto& c : nlohmann::json::parse(resume ? rec.history_columns : "[]")) cols.push_back(c.get<std::string>());
  NdjsonIngest ingest(std::move(cols), resume,
                      [this, &rec](const std::string& event, const std::string& data) { hub_.publish(rec.id, event, data); });
  ingest.batch_rows = cfg_.batch_rows;
  RunBatch batch;
  auto last_flush = Clock::now();
  bool term_sent = cancel || stopping;
  auto term_time = Clock::now();
  bool kill_sent = false;

  auto flush = [&] {
    if (!batch.empty()) store_.apply_batch(rec.id, batch);
    batch = RunBatch{};
    last_flush = Clock::now();
  };

  auto check_signals = [&] {
    {
      std::lock_guard lock(m_);
      cancel = active_[rec.id].cancel;
      stopping = stopping_;
    }
    if ((cancel || stopping) && !term_sent) {
      ::kill(-pid, SIGTERM);
      term_sent = true;
      term_time = Clock::now();
    }
    if (term_sent && !kill_sent && Clock::now() - term_time > std::chrono::duration<double>(cfg_.cancel_grace)) {
      ::kill(-pid, SIGKILL);
      kill_sent = true;
    }
  };

  char chunk[65536];
  for (;;) {
    pollfd p{out_pipe[0], POLLIN, 0};
    const int r = ::poll(&p, 1, 200);
    if (r > 0) {
      const ssize_t n = ::read(out_pipe[0], chunk, sizeof chunk);
      if (n == 0) break;  // EOF: the child closed stdout (it exited)
      if (n < 0) {
        if (errno == EINTR || errno == EAGAIN) continue;
        break;
      }
      ingest.feed(std::string_view(chunk, static_cast<std::size_t>(n)), batch, flush);
    } else if (r < 0 && errno != EINTR) {
      break;
    }
    if (Clock::now() - last_flush > std::chrono::duration<double>(cfg_.batch_seconds)) flush();
    check_signals();
  }
  ::close(out_pipe[0]);
  guard.fd = -1;
  ingest.finish(batch, flush);
  const std::optional<std::string>& summary = ingest.summary();
  const std::optional<std::string>& error_message = ingest.error_message();
  int status = 0;
  for (;;) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) break;
    check_signals();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  guard.reaped = true;
  flush();
  std::error_code rm;
  fs::remove(dir / "child.pid", rm);

  const std::string now = now_rfc3339();
  const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && summary && fs::exists(dir / "result.h5");
  if (ok) {
    store_.finish(rec.id, "succeeded", summary, std::nullopt, 0, now);
    publish_state(rec.id, "succeeded");
  } else if (cancel) {
    store_.finish(rec.id, "canceled", std::nullopt, "canceled while running (" + describe_status(status) + ")",
                  status_code(status), now);
    publish_state(rec.id, "canceled");
  } else if (stopping) {
    // The server is stopping: the run is not the run's fault. Queued again, to resume
    // from its checkpoint when there is one; this start is not counted.
    const bool has_ckpt = fs::exists(dir / "checkpoint");
    store_.requeue(rec.id, has_ckpt,
                   has_ckpt ? "the server stopped; it resumes from its checkpoint at the next start"
                            : "the server stopped before its first checkpoint; it starts again at the next start");
    store_.uncount_attempt(rec.id);
    publish_state(rec.id, "queued");
  } else {
    std::string why = error_message ? *error_message : "the engine ended with " + describe_status(status);
    if (error_message) why += " (" + describe_status(status) + ")";
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) why = "the engine exited 0 without a summary or result.h5";
    const std::string tail = log_tail(log_path, log_start);
    if (!tail.empty()) why += "\n--- log tail ---\n" + tail;
    store_.finish(rec.id, "failed", summary, why, status_code(status), now);
    publish_state(rec.id, "failed");
  }
}

}  // namespace tube::server
