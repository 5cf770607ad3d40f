// Who owns a data folder. A second dem-server on the same --data would recover the
// first one's "running" runs (killing their engines) and take work from the same
// queue, so one process at a time owns the folder: an exclusive flock on
// DIR/server.lock, which the kernel releases when the process ends however it ends
// (a kill -9 leaves no stale lock). The holder writes its pid and what it does into
// the file, so that the next one can say who has it.
//
// `dem-server serve`, `prune` and `restore` take the lock; `backup` and the token
// commands do not (they work beside a running server through SQLite's own locking).
#pragma once

#include <stdexcept>
#include <string>

namespace tube::server {

// The folder is locked by another process; what() names it ("... pid 1234 (serve,
// since ...)").
struct DataLockError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class DataLock {
 public:
  // Takes DIR/server.lock without waiting; `what` ("serve", "prune", ...) goes into
  // the file beside the pid. Throws DataLockError when another process holds it and
  // std::runtime_error when the file cannot be made.
  DataLock(const std::string& dir, const std::string& what);
  DataLock(const DataLock&) = delete;
  DataLock& operator=(const DataLock&) = delete;
  ~DataLock();

  // The holder of DIR's lock as "pid N (what, since T)", or "" when nobody holds it.
  static std::string holder(const std::string& dir);

 private:
  int fd_ = -1;
};

}  // namespace tube::server
