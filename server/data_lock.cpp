#include "data_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "ids.hpp"

namespace tube::server {

namespace {

std::string lock_path(const std::string& dir) { return (std::filesystem::path(dir) / "server.lock").string(); }

// "pid 1234 (serve, since 2026-...)" from the file's "pid\nwhat\nsince\n".
std::string describe(int fd) {
  char buf[512];
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  if (n <= 0) return "a process that is starting (no pid written yet)";
  buf[n] = '\0';
  std::string text(buf), parts[3];
  for (int k = 0, at = 0; k < 3; ++k) {
    const auto nl = text.find('\n', static_cast<std::size_t>(at));
    parts[k] = text.substr(static_cast<std::size_t>(at), nl == std::string::npos ? std::string::npos
                                                                              : nl - static_cast<std::size_t>(at));
    if (nl == std::string::npos) break;
    at = static_cast<int>(nl + 1);
  }
  return "pid " + parts[0] + " (dem-server " + parts[1] + ", since " + parts[2] + ")";
}

}  // namespace

DataLock::DataLock(const std::string& dir, const std::string& what) {
  const std::string path = lock_path(dir);
  // O_CLOEXEC: the engine children must not inherit the lock (a child outliving a
  // killed server would keep the folder locked).
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error("cannot open the lock file " + path + ": " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::string who = err == EWOULDBLOCK ? describe(fd_) : std::string();
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw DataLockError("the data folder " + dir + " is in use by " + who +
                          ": one server per data folder (stop that one first, or give another --data)");
    throw std::runtime_error("cannot lock " + path + ": " + std::strerror(err));
  }
  const std::string text = std::to_string(::getpid()) + "\n" + what + "\n" + now_rfc3339() + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    // The lock holds without the note; only the next one's message is poorer.
  }
}

DataLock::~DataLock() {
  if (fd_ < 0) return;
  // Emptied before the unlock: a later reader never names a process that is gone.
  if (::ftruncate(fd_, 0) != 0) {
  }
  ::flock(fd_, LOCK_UN);
  ::close(fd_);
}

std::string DataLock::holder(const std::string& dir) {
  const int fd = ::open(lock_path(dir).c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return "";
  std::string who;
  if (::flock(fd, LOCK_SH | LOCK_NB) == 0) {
    ::flock(fd, LOCK_UN);
  } else if (errno == EWOULDBLOCK) {
    who = describe(fd);
  }
  ::close(fd);
  return who;
}

}  // namespace tube::server
