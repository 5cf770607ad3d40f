#include "local_launcher.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

#include "child_setup.hpp"

extern char** environ;

namespace tube::server {

namespace fs = std::filesystem;

void kill_local_survivor(const fs::path& dir) {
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

LocalLauncher::~LocalLauncher() {
  for (auto& [h, c] : children_)
    if (c.out_fd >= 0) ::close(c.out_fd);
}

std::string LocalLauncher::start(const Attempt& a) {
  const fs::path log_path = a.dir / "log";
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw LaunchError(std::string("cannot open the run's log: ") + std::strerror(errno), false);

  // Everything the child needs is built before fork(): after it, only
  // async-signal-safe calls until exec.
  std::vector<std::string> args = a.argv;
  std::vector<char*> argv;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "OMP_NUM_THREADS=", 16) != 0) env.emplace_back(*e);
  env.push_back("OMP_NUM_THREADS=" + std::to_string(a.threads));
  std::vector<char*> envp;
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);

  int out_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) {
    ::close(log_fd);
    throw LaunchError(std::string("pipe failed: ") + std::strerror(errno), false);
  }
  const int devnull = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  const pid_t parent = ::getpid();
  const std::string dir_text = a.dir.string();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd), ::close(out_pipe[0]), ::close(out_pipe[1]), ::close(devnull);
    throw LaunchError(std::string("fork failed: ") + std::strerror(errno), false);
  }
  if (pid == 0) {
    // Its own group, the run folder as working directory, signals unblocked and at
    // their defaults, SIGKILL when the server dies, no descriptor of the server's.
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
  // The executor reads every child from one thread: no read may block it.
  ::fcntl(out_pipe[0], F_SETFL, ::fcntl(out_pipe[0], F_GETFL) | O_NONBLOCK);
  try {
    write_file_atomic(a.dir / "child.pid", std::to_string(pid) + "\n");
  } catch (...) {
  }
  const std::string handle = std::to_string(pid);
  children_[handle] = Child{pid, out_pipe[0], a.dir, std::nullopt};
  return handle;
}

int LocalLauncher::output_fd(const std::string& handle) const {
  const auto it = children_.find(handle);
  return it == children_.end() ? -1 : it->second.out_fd;
}

std::vector<AttemptState> LocalLauncher::poll(const std::vector<std::string>& handles) {
  std::vector<AttemptState> out;
  for (const std::string& h : handles) {
    AttemptState st;
    auto it = children_.find(h);
    if (it == children_.end()) {
      st.phase = AttemptState::Phase::ended;
      st.how = "no such child";
      out.push_back(st);
      continue;
    }
    Child& c = it->second;
    if (!c.status) {
      int status = 0;
      pid_t w;
      while ((w = ::waitpid(c.pid, &status, WNOHANG)) < 0 && errno == EINTR) {
      }
      if (w == c.pid) c.status = status;
      else if (w < 0) c.status = 0;  // not our child any more (cannot happen): treat as gone
    }
    if (c.status) {
      st.phase = AttemptState::Phase::ended;
      st.exit_status = wait_status_code(*c.status);
      st.how = describe_wait_status(*c.status);
    }
    out.push_back(st);
  }
  return out;
}

void LocalLauncher::stop(const std::string& handle, bool hard) {
  auto it = children_.find(handle);
  // A reaped child's group id may be anyone's now.
  if (it == children_.end() || it->second.status) return;
  ::kill(-it->second.pid, hard ? SIGKILL : SIGTERM);
}

void LocalLauncher::forget(const std::string& handle) {
  auto it = children_.find(handle);
  if (it == children_.end()) return;
  if (it->second.out_fd >= 0) ::close(it->second.out_fd);
  std::error_code ec;
  fs::remove(it->second.dir / "child.pid", ec);
  children_.erase(it);
}

}  // namespace tube::server
