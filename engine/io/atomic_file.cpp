#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace tube {

namespace {

std::string errno_text(int err) { return std::strerror(err); }

// Removes the .tmp unless released (the rename consumed it).
struct TmpGuard {
  std::string path;
  bool armed = true;
  ~TmpGuard() {
    if (armed) ::unlink(path.c_str());
  }
};

}  // namespace

void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& what) {
  auto fail = [&](const std::string& why) -> void {
    throw std::runtime_error(what + " '" + path + "': " + why);
  };
  if (path.empty()) throw std::runtime_error(what + ": empty path");
  const std::string tmp = path + ".tmp";
  TmpGuard guard{tmp};
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    guard.armed = false;  // not created by us: leave it
    fail("cannot create '" + tmp + "': " + errno_text(errno));
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      fail("cannot write '" + tmp + "': " + errno_text(err));
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    fail("cannot sync '" + tmp + "': " + errno_text(err));
  }
  if (::close(fd) != 0) fail("cannot close '" + tmp + "': " + errno_text(errno));
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    fail("cannot rename '" + tmp + "' over it: " + errno_text(errno));
  }
  guard.armed = false;
  // The directory: best effort, as some file systems refuse fsync on one, and
  // the rename has happened by now.
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_CLOEXEC | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace tube
