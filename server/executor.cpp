#include "executor.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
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

#include "child_setup.hpp"
#include "ids.hpp"

extern char** environ;

namespace tube::server {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// Writes `text` to `path` atomically (temporary name, fsync, rename).
void write_file_atomic(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  // Named by the file's name only: the message may become a run's error, which
  // users read, and the server's folders are not theirs to see.
  if (fd < 0) throw std::runtime_error("cannot write " + tmp.filename().string() + ": " + std::strerror(errno));
  std::size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::write(fd, text.data() + off, text.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      throw std::runtime_error("cannot write " + tmp.filename().string() + ": " + std::strerror(errno));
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

// How the engine ended, as the end of a sentence about it: "exited with code 3
// (invalid spec)", "was killed by signal 9 (SIGKILL, Killed)". The codes are the
// engine CLI's (README).
std::string describe_status(int status) {
  if (WIFEXITED(status)) {
    const int code = WEXITSTATUS(status);
    std::string what = "exited with code " + std::to_string(code);
    if (code == 1) what += " (the run failed)";
    if (code == 2) what += " (a usage error)";
    if (code == 3) what += " (invalid spec)";
    if (code == 127) what += " (the engine binary could not be started)";
    if (code == 128 + SIGTERM || code == 128 + SIGINT)
      what = std::string("stopped on ") + (code == 128 + SIGTERM ? "SIGTERM" : "SIGINT") + " (exit code " +
             std::to_string(code) + ")";
    return what;
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* abbrev = sigabbrev_np(sig);
    return "was killed by signal " + std::to_string(sig) + " (" + (abbrev ? "SIG" + std::string(abbrev) + ", " : "") +
           strsignal(sig) + ")";
  }
  return "ended with wait status " + std::to_string(status);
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
  // Children run in their run folder (older ones named it on their command line).
  const std::string proc = "/proc/" + std::to_string(pid);
  std::error_code ec;
  const fs::path cwd = fs::read_symlink(proc + "/cwd", ec);
  const bool here = !ec && cwd == fs::weakly_canonical(dir, ec);
  std::ifstream cf(proc + "/cmdline", std::ios::binary);
  std::string cmd((std::istreambuf_iterator<char>(cf)), std::istreambuf_iterator<char>());
  if (!here && cmd.find(dir.string()) == std::string::npos) return;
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

// The checkpoint a resume may start from. The engine writes `checkpoint` before it
// prints the line that says so, and the rows before that line may still be in the
// pipe: a server killed in between would resume past rows it never stored (a gap in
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
    : store_(store), hub_(hub), cfg_(cfg), engine_(std::move(engine_path)) {}

Executor::~Executor() { stop(); }

void Executor::terminate(Active& a) {
  if (a.pid <= 0 || a.term_sent) return;
  ::kill(-a.pid, SIGTERM);
  a.term_sent = true;
  a.term_time = Clock::now();
}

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
    const bool resume = resumable_checkpoint(dir);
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
    terminate(it->second);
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
      terminate(a);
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
  const bool resume = rec.resume && resumable_checkpoint(dir);
  if (!resume) {
    // A fresh start: nothing of an earlier attempt may mix into this one.
    std::error_code ec;
    fs::remove(dir / "checkpoint", ec);
    fs::remove(dir / "checkpoint.committed", ec);
    fs::remove(dir / "result.h5", ec);
    if (rec.resume) store_.reset_outputs(rec.id);
  }

  std::ofstream(dir / kCommitMarker).flush();
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error(std::string("cannot open the run's log: ") + std::strerror(errno));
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
  // Paths relative to the run folder, the child's working directory: what the
  // engine says about its files (the log, its errors) names no server path, and a
  // sample given by run id is read from ../<id>/result.h5.
  std::vector<std::string> args = {engine_, "run", "spec.json", "--out", ".", "--runs-dir", "..",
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
  const std::string dir_text = dir.string();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd), ::close(out_pipe[0]), ::close(out_pipe[1]), ::close(devnull);
    throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  }
  if (pid == 0) {
    if (!prepare_engine_child(parent, dir_text.c_str(), devnull, out_pipe[1], log_fd)) ::_exit(127);
    ::execve(argv[0], argv.data(), envp.data());
    const char msg[] = "dem-server: cannot execute the engine binary\n";
    if (::write(2, msg, sizeof msg - 1) < 0) {
    }
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also here: whichever runs first, the group exists before any kill
  ::close(out_pipe[1]);
  ::close(devnull);
  ::close(log_fd);
  try {
    write_file_atomic(dir / "child.pid", std::to_string(pid) + "\n");
  } catch (...) {
  }
  bool cancel = false, stopping = false;
  {
    std::lock_guard lock(m_);
    Active& a = active_[rec.id];
    a.pid = pid;
    cancel = a.cancel;
    stopping = stopping_;
    if (cancel || stopping) terminate(a);
  }
  publish_state(rec.id, "running");

  // --- reading the child's NDJSON ---
  nlohmann::ordered_json columns = nlohmann::ordered_json::parse(resume ? rec.history_columns : "[]");
  std::vector<std::string> cols;
  for (const auto& c : columns) cols.push_back(c.get<std::string>());
  RunBatch batch;
  std::optional<std::string> summary, error_message;
  bool first_record = true;
  auto last_flush = Clock::now();
  std::string buf;
  bool kill_sent = false;

  auto flush = [&] {
    if (!batch.empty()) store_.apply_batch(rec.id, batch);
    batch = RunBatch{};
    last_flush = Clock::now();
  };
  auto handle_line = [&](const std::string& line) {
    if (line.empty()) return;
    nlohmann::ordered_json j;
    try {
      j = nlohmann::ordered_json::parse(line);
    } catch (const std::exception&) {
      return;  // not a record (the engine writes only JSON lines; be lenient)
    }
    if (!j.is_object() || !j.contains("type")) return;
    const std::string type = j["type"].is_string() ? j["type"].get<std::string>() : "";
    j.erase("type");
    const std::int64_t step = j.contains("step") && j["step"].is_number() ? j["step"].get<std::int64_t>() : 0;
    if ((type == "history" || type == "event") && first_record) {
      first_record = false;
      // A resumed child repeats every record after its checkpoint, in the same order
      // and bits: what is stored from its first record's step on is replaced.
      if (resume) batch.truncate_from_step = step;
    }
    if (type == "progress") {
      batch.progress = j.value("fraction", 0.0);
      batch.progress_detail = j.dump();
      hub_.publish(rec.id, "progress", j.dump());
    } else if (type == "history") {
      bool changed = false;
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (std::find(cols.begin(), cols.end(), it.key()) == cols.end()) {
          cols.push_back(it.key());
          changed = true;
        }
      }
      std::string data = "[";
      for (std::size_t k = 0; k < cols.size(); ++k) {
        if (k) data += ',';
        auto it = j.find(cols[k]);
        data += (it == j.end() || !it->is_number()) ? "null" : it->dump();
      }
      data += ']';
      batch.history.emplace_back(step, std::move(data));
      if (changed) batch.history_columns = nlohmann::json(cols).dump();
    } else if (type == "event") {
      batch.events.emplace_back(step, j.dump());
      hub_.publish(rec.id, "engine_event", j.dump());
    } else if (type == "checkpoint") {
      // Everything before this line precedes the checkpoint: commit it now, so
      // a kill -9 of the server can only lose records the resumed child repeats
      // (no gap in the stored history).
      flush();
      commit_checkpoint(dir);
    } else if (type == "summary") {
      summary = j.dump();
    } else if (type == "error") {
      error_message = j.value("message", std::string("the engine reported an error"));
      if (j.contains("where") && !j["where"].is_null()) *error_message += " (at " + j["where"].dump() + ")";
    }
    if (batch.history.size() + batch.events.size() >= cfg_.batch_rows) flush();
  };

  auto check_signals = [&] {
    bool term_sent = false;
    Clock::time_point term_time;
    {
      std::lock_guard lock(m_);
      Active& a = active_[rec.id];
      cancel = a.cancel;
      stopping = stopping_;
      if (cancel || stopping) terminate(a);
      term_sent = a.term_sent;
      term_time = a.term_time;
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
      buf.append(chunk, static_cast<std::size_t>(n));
      std::size_t start = 0, nl;
      while ((nl = buf.find('\n', start)) != std::string::npos) {
        handle_line(buf.substr(start, nl - start));
        start = nl + 1;
      }
      buf.erase(0, start);
    } else if (r < 0 && errno != EINTR) {
      break;
    }
    if (Clock::now() - last_flush > std::chrono::duration<double>(cfg_.batch_seconds)) flush();
    check_signals();
  }
  ::close(out_pipe[0]);
  if (!buf.empty()) handle_line(buf);
  int status = 0;
  for (;;) {
    const pid_t w = ::waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) break;
    check_signals();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  flush();
  std::error_code rm;
  fs::remove(dir / "child.pid", rm);
  {
    // A cancel or stop may have come after the last look (the child can end before
    // the loop sees the flag): the outcome follows what was asked of it.
    std::lock_guard lock(m_);
    cancel = active_[rec.id].cancel;
    stopping = stopping_;
  }

  const std::string now = now_rfc3339();
  const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0 && summary && fs::exists(dir / "result.h5");
  if (ok) {
    // The engine removed its checkpoint; the second name goes too.
    std::error_code ec;
    fs::remove(dir / "checkpoint.committed", ec);
    store_.finish(rec.id, "succeeded", summary, std::nullopt, 0, now);
    publish_state(rec.id, "succeeded");
  } else if (cancel) {
    std::string why = "canceled while running: the engine " + describe_status(status);
    if (kill_sent) {
      std::ostringstream grace;
      grace << cfg_.cancel_grace;
      why += ", after it did not stop within --cancel-grace " + grace.str() + " s of its SIGTERM";
    }
    if (fs::exists(dir / "checkpoint")) why += "; its checkpoint is kept";
    store_.finish(rec.id, "canceled", std::nullopt, why, status_code(status), now);
    publish_state(rec.id, "canceled");
  } else if (stopping) {
    // The server is stopping: the run is not the run's fault. Queued again, to resume
    // from its checkpoint when there is one; this start is not counted.
    const bool has_ckpt = fs::exists(dir / "checkpoint.committed");
    store_.requeue(rec.id, has_ckpt,
                   has_ckpt ? "the server stopped; it resumes from its checkpoint at the next start"
                            : "the server stopped before its first checkpoint; it starts again at the next start");
    store_.uncount_attempt(rec.id);
    publish_state(rec.id, "queued");
  } else {
    std::string why = error_message ? *error_message : "the engine " + describe_status(status);
    if (error_message) why += " (the engine " + describe_status(status) + ")";
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) why = "the engine exited 0 without a summary or result.h5";
    const std::string tail = log_tail(log_path, log_start);
    if (!tail.empty()) why += "\n--- log tail ---\n" + tail;
    store_.finish(rec.id, "failed", summary, why, status_code(status), now);
    publish_state(rec.id, "failed");
  }
}

}  // namespace tube::server
