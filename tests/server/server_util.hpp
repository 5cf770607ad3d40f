// Helpers for the dem-server tests: a real dem-server process on a free loopback
// port with a fresh data folder (STYLE.md 14), an HTTP client for it, and waiting
// for run states. Each test starts its own server and always stops it.
#pragma once

#include <gtest/gtest.h>
#include <httplib.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "temp_dir.hpp"

namespace tube::server_test {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

inline fs::path bin(const std::string& name) { return fs::path(TUBE_BIN_DIR) / name; }

using test::TempDir;
using test::read_text;

// A port nobody listens on now (the kernel's pick for port 0).
inline int free_port() {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(s);
  return ntohs(a.sin_port);
}

// Raw HTTP/1.1 over a loopback socket, for what httplib's client will not send
// (chunked uploads of our choosing, paths exactly as written): the whole answer, read
// until the server closes the connection (the request says Connection: close).
inline std::string raw_request(int port, const std::string& request) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<uint16_t>(port));
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return "[connect failed]";
  std::size_t off = 0;
  while (off < request.size()) {
    const ssize_t n = ::send(s, request.data() + off, request.size() - off, MSG_NOSIGNAL);
    if (n <= 0) break;
    off += static_cast<std::size_t>(n);
  }
  // No shutdown(SHUT_WR): the request says Connection: close, the server ends it.
  timeval tv{10, 0};
  ::setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = ::recv(s, buf, sizeof buf, 0)) > 0) out.append(buf, static_cast<std::size_t>(n));
  if (n < 0) out += "\n[recv failed: " + std::string(std::strerror(errno)) + "]";
  ::close(s);
  return out;
}

// Runs `dem-server args...` to completion; returns (exit code, stdout, stderr).
struct Output {
  int code = -1;
  std::string out, err;
};
// With timeout_s > 0 the command is killed after that many seconds (exit code 124):
// for a command that, broken, would run on (a server that should not have started).
inline Output run_server_command(const std::vector<std::string>& args, const fs::path& tmp, int timeout_s = 0) {
  // Single-quoted words; appends only (GCC 12 warns falsely on "lit" + string chains).
  auto quoted = [](const std::string& w) {
    std::string q = "'";
    q.append(w);
    q.append("'");
    return q;
  };
  std::string cmd = timeout_s > 0 ? "timeout -s KILL " + std::to_string(timeout_s) + " " : std::string();
  cmd.append(quoted(bin("dem-server").string()));
  for (const auto& a : args) cmd.append(" ").append(quoted(a));
  const fs::path o = tmp / "cmd.out", e = tmp / "cmd.err";
  cmd.append(" >").append(quoted(o.string())).append(" 2>").append(quoted(e.string()));
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, read_text(o), read_text(e)};
}

// A dem-server child process with its data folder.
class Server {
 public:
  explicit Server(fs::path data, std::vector<std::string> extra = {}, int port = 0)
      : data_(std::move(data)), extra_(std::move(extra)), port_(port) {
    start();
  }
  ~Server() { stop(); }
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  void start() {
    // Port 0 unless one is given: the server binds a free port itself and names it
    // in its log (no race between tests running in parallel).
    std::vector<std::string> args = {bin("dem-server").string(), "--data", data_.string(), "--port",
                                     std::to_string(fixed_port_ ? fixed_port_ : 0), "--checkpoint-every", "0.3",
                                     "--cancel-grace", "1"};
    args.insert(args.end(), extra_.begin(), extra_.end());
    log_ = data_.string() + ".server.log";
    std::error_code ec;
    const auto log_start = fs::exists(log_) ? fs::file_size(log_, ec) : 0;  // a restart appends
    pid_ = ::fork();
    if (pid_ == 0) {
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    // The port from the log line, then ready when /health answers.
    const std::string tag = "listening on http://127.0.0.1:";
    bool named = false;
    for (int k = 0; k < 1500 && !named; ++k) {  // 30 s: a loaded CI machine starts slowly
      const std::string all = read_text(log_);
      const std::string text = all.size() > log_start ? all.substr(log_start) : std::string();
      // Only a whole line counts: the port is followed by " (data ...".
      const auto at = text.rfind(tag);
      if (at != std::string::npos && text.find(" (", at + tag.size()) != std::string::npos) {
        port_ = std::atoi(text.c_str() + at + tag.size());
        named = true;
        break;
      }
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        throw std::runtime_error("dem-server exited at start:\n" + text);
      }
      std::this_thread::sleep_for(20ms);
    }
    if (!named) throw std::runtime_error("dem-server did not name its port within 30 s:\n" + read_text(log_));
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(0, 200000);
    for (int k = 0; k < 300; ++k) {
      if (auto r = c.Get("/health"); r && r->status == 200) return;
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        pid_ = -1;
        throw std::runtime_error("dem-server exited at start:\n" + read_text(log_));
      }
      std::this_thread::sleep_for(50ms);
    }
    throw std::runtime_error("dem-server did not answer /health:\n" + read_text(log_));
  }
  // Graceful stop (SIGTERM); returns the exit code.
  int stop() {
    if (pid_ <= 0) return 0;
    ::kill(pid_, SIGTERM);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
  }
  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(30, 0);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const fs::path& data() const { return data_; }
  std::string log() const { return read_text(log_); }

 private:
  fs::path data_;
  std::vector<std::string> extra_;
  int port_;
  int fixed_port_ = port_;
  pid_t pid_ = -1;
  std::string log_;
};

inline json body_json(const httplib::Result& r) {
  if (!r) return nullptr;
  try {
    return json::parse(r->body);
  } catch (...) {
    return nullptr;
  }
}

inline httplib::Result post_json(httplib::Client& c, const std::string& path, const json& body) {
  return c.Post(path.c_str(), body.dump(), "application/json");
}

// POSTs `body` to a collection ("/runs", "/campaigns"); the new item's id (empty with
// a test failure unless the answer is 201 with Location: <collection>/<id>).
inline std::string post_created(httplib::Client& c, const std::string& collection, const json& body) {
  auto r = post_json(c, collection, body);
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 201) << r->body;
  if (r->status != 201) return "";
  const json j = body_json(r);
  EXPECT_EQ(r->get_header_value("Location"), collection + "/" + j["id"].get<std::string>());
  return j["id"];
}

// Submits a spec; the run's id (empty with a test failure when not 201).
inline std::string submit(httplib::Client& c, const json& spec) { return post_created(c, "/runs", spec); }

// Polls GET /runs/{id} until its state is one of `states`; returns the run.
inline json wait_state(httplib::Client& c, const std::string& id, const std::vector<std::string>& states,
                       std::chrono::seconds timeout = 90s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  json run;
  while (std::chrono::steady_clock::now() < end) {
    run = body_json(c.Get(("/runs/" + id).c_str()));
    if (run.is_object())
      for (const auto& s : states)
        if (run["state"] == s) return run;
    std::this_thread::sleep_for(50ms);
  }
  ADD_FAILURE() << "run " << id << " did not reach the expected state; last: " << run.dump(2);
  return run;
}

inline bool is_final(const json& run) {
  return run.is_object() && (run["state"] == "succeeded" || run["state"] == "failed" || run["state"] == "canceled");
}

// Small fast specs of each kind (tests/integration has the same sizes).
inline json radial_spec() {
  return {{"kind", "radial"}, {"radial", {{"max_displacement", 5e-5}}}, {"output", {{"history_every", 1e-4}}}, {"threads", 1}};
}
// The default radial run: about 2 s, long enough to checkpoint and kill.
inline json long_radial_spec() { return {{"kind", "radial"}, {"threads", 1}}; }
// A plate 5 x slower: ~10 s, to be canceled or listened to for a while.
inline json slow_radial_spec() { return {{"kind", "radial"}, {"threads", 1}, {"radial", {{"plate_velocity", 0.002}}}}; }
// Comes to rest and is seated within max_time (an unsettled sample is refused as an
// oedometer's sample run).
inline json deposition_spec() {
  return {{"kind", "deposition"},
          {"threads", 1},
          {"deposition",
           {{"clusters", 2}, {"mould_diameter", 0.04}, {"initial_speed", 0.0}, {"max_time", 1.5},
            {"orientations", "horizontal"}, {"rest_kinetic_energy", 1e-2}, {"rest_time", 0.01}}},
          {"output", {{"history_every", 0.001}}}};
}
inline json oedometer_spec(const json& sample) {
  return {{"kind", "oedometer"},
          {"threads", 1},
          {"oedometer", {{"sample", sample}, {"plate_velocity", 0.5}, {"max_strain", 0.05}}},
          {"output", {{"history_every", 2e-4}}}};
}

}  // namespace tube::server_test
