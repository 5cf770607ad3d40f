#include "engine_check.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "ids.hpp"

extern char** environ;

namespace tube::server {

namespace fs = std::filesystem;

namespace {

void replace_all(std::string& s, const std::string& from, const std::string& to) {
  if (from.empty()) return;
  for (std::size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
}

}  // namespace

EngineCheck engine_validate(const std::string& engine, const std::string& tmp_dir, const std::string& spec_json,
                            double timeout_s, const std::string& sample_file, const std::string& sample_name) {
  EngineCheck out;
  std::error_code ec;
  fs::create_directories(tmp_dir, ec);
  const fs::path spec = fs::path(tmp_dir) / ("check-" + new_run_id() + ".json");
  {
    std::ofstream f(spec);
    f << spec_json;
    if (!f) {
      out.note = "cannot write " + spec.string();
      return out;
    }
  }
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove(p, e);
    }
  } cleanup{spec};

  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    out.note = std::string("pipe: ") + std::strerror(errno);
    return out;
  }
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]), ::close(out_pipe[1]);
    out.note = std::string("pipe: ") + std::strerror(errno);
    return out;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err_pipe[1], 2);
  // The child starts with no signal blocked and the default dispositions (the
  // server's threads block and ignore some).
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::string a0 = engine, a1 = "validate", a2 = spec.string();
  char* argv[] = {a0.data(), a1.data(), a2.data(), nullptr};
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, engine.c_str(), &fa, &attr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (rc != 0) {
    ::close(out_pipe[0]), ::close(err_pipe[0]);
    out.note = "cannot start " + engine + ": " + std::strerror(rc);
    return out;
  }
  // Both pipes read to their end, or the deadline.
  std::string so, se;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  int open = 2;
  bool timed_out = false;
  char buf[65536];
  while (open > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    const int r = ::poll(fds, 2, static_cast<int>(std::min<long long>(left.count(), 1000)));
    if (r < 0 && errno != EINTR) break;
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = ::read(fds[k].fd, buf, sizeof buf);
      if (n > 0) {
        std::string& dst = k == 0 ? so : se;
        if (dst.size() < (4u << 20)) dst.append(buf, static_cast<std::size_t>(n));
      } else if (n == 0 || (errno != EINTR && errno != EAGAIN)) {
        ::close(fds[k].fd);
        fds[k].fd = -1;
        --open;
      }
    }
  }
  for (const pollfd& p : fds)
    if (p.fd >= 0) ::close(p.fd);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    out.note = "the engine's check took longer than " + std::to_string(static_cast<int>(timeout_s)) + " s";
    return out;
  }
  if (!WIFEXITED(status) || (WEXITSTATUS(status) != 0 && WEXITSTATUS(status) != 3)) {
    out.note = "the engine's check ended with status " + std::to_string(status);
    return out;
  }
  out.ran = true;
  out.valid = WEXITSTATUS(status) == 0;
  if (!out.valid) {
    // stdout: {"valid": false, "syntax_error": ..., "errors": [...]}
    const nlohmann::json j = nlohmann::json::parse(so, nullptr, false);
    if (!j.is_object() || !j.contains("errors") || !j["errors"].is_array()) {
      out.ran = false;
      out.note = "the engine's check did not say why the spec is invalid";
      return out;
    }
    out.errors = nlohmann::json::array();
    for (const auto& e : j["errors"]) {
      std::string m = e.value("message", std::string());
      replace_all(m, spec.string(), "the spec");
      replace_all(m, sample_file, sample_name);
      out.errors.push_back({{"pointer", e.value("pointer", std::string())}, {"message", m}});
    }
    return out;
  }
  const std::string tag = "dem: valid; ";
  if (const auto at = se.find(tag); at != std::string::npos) {
    const long long n = std::atoll(se.c_str() + at + tag.size());
    if (n > 0) out.bodies = n;
  }
  return out;
}

}  // namespace tube::server
