#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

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

// fsync of an open descriptor, then close; the reason of the first failure, or "".
std::string sync_and_close(int fd) {
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    return "cannot sync the temporary file: " + errno_text(err);
  }
  if (::close(fd) != 0) return "cannot close the temporary file: " + errno_text(errno);
  return "";
}

// The rename and the directory's sync: best effort, as some file systems refuse
// fsync on a directory, and the rename has happened by then.
void rename_and_sync_dir(const std::string& tmp, const std::string& path, const std::string& what) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw AtomicFileError(what, path, "cannot rename the temporary file over it: " + errno_text(errno));
  }
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  const int dfd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_CLOEXEC | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace

void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& what) {
  if (path.empty()) throw AtomicFileError(what, path, "empty path");
  const std::string tmp = path + ".tmp";
  TmpGuard guard{tmp};
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    guard.armed = false;  // not created by us: leave it
    throw AtomicFileError(what, path, "cannot create the temporary file: " + errno_text(errno));
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw AtomicFileError(what, path, "cannot write the temporary file: " + errno_text(err));
    }
    done += static_cast<std::size_t>(n);
  }
  if (const std::string why = sync_and_close(fd); !why.empty()) throw AtomicFileError(what, path, why);
  rename_and_sync_dir(tmp, path, what);
  guard.armed = false;
}

void commit_file_atomically(const std::string& tmp, const std::string& path, const std::string& what) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw AtomicFileError(what, path, "cannot open the temporary file to sync: " + errno_text(errno));
  if (const std::string why = sync_and_close(fd); !why.empty()) throw AtomicFileError(what, path, why);
  rename_and_sync_dir(tmp, path, what);
}

}  // namespace tube
