#include "launcher.hpp"

#include <signal.h>
#include <sys/wait.h>

#include <cstring>
#include <fstream>

#include "io/atomic_file.hpp"
#include "local_launcher.hpp"
#include "slurm_launcher.hpp"

namespace tube::server {

namespace fs = std::filesystem;

std::unique_ptr<Launcher> make_launcher(const ServerConfig& cfg) {
  if (cfg.launcher == "slurm") return std::make_unique<SlurmLauncher>(cfg);
  return std::make_unique<LocalLauncher>(cfg.workers);
}

void write_file_atomic(const fs::path& path, const std::string& text) {
  try {
    write_file_atomically(path.string(), text, "run file");
  } catch (const AtomicFileError& e) {
    // Named by the file's name only: the message may become a run's error, which
    // users read, and the server's folders are not theirs to see.
    throw std::runtime_error("cannot write " + path.filename().string() + ": " + e.reason());
  }
}

std::string log_tail(const fs::path& log, std::uintmax_t from, std::size_t max_bytes) {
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

std::string describe_exit_code(std::int64_t code) {
  if (code == 128 + SIGTERM || code == 128 + SIGINT)
    return std::string("stopped on ") + (code == 128 + SIGTERM ? "SIGTERM" : "SIGINT") + " (exit code " +
           std::to_string(code) + ")";
  std::string what = "exited with code " + std::to_string(code);
  if (code == 1) what += " (the run failed)";
  if (code == 2) what += " (a usage error)";
  if (code == 3) what += " (invalid spec)";
  if (code == 127) what += " (the engine binary could not be started)";
  return what;
}

std::string describe_wait_status(int status) {
  if (WIFEXITED(status)) return describe_exit_code(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* abbrev = sigabbrev_np(sig);
    return "was killed by signal " + std::to_string(sig) + " (" + (abbrev ? "SIG" + std::string(abbrev) + ", " : "") +
           strsignal(sig) + ")";
  }
  return "ended with wait status " + std::to_string(status);
}

std::int64_t wait_status_code(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace tube::server
