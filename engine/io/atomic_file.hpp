// Whole-file writes that are complete or absent: the bytes go to `path + ".tmp"`,
// which is synced, renamed over `path` (atomic on POSIX: readers see the old file
// or the new one) and the directory synced so that the rename is durable. The one
// implementation of that sequence: the checkpoint, XDMF and result.h5 writers and
// the job service's run-folder files all use it.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace tube {

// What both functions throw: what() is "<what> '<path>': <reason>"; reason() alone
// names no folder ("cannot sync the temporary file: Input/output error"), for a
// message read by users who must not see the server's paths.
class AtomicFileError : public std::runtime_error {
 public:
  AtomicFileError(const std::string& what, const std::string& path, const std::string& reason)
      : std::runtime_error(what + " '" + path + "': " + reason), reason_(reason) {}
  const std::string& reason() const { return reason_; }

 private:
  std::string reason_;
};

// Throws AtomicFileError on any I/O failure; `path` is then untouched and the .tmp
// removed (unless it was not ours to remove: a .tmp that could not even be created
// is left alone).
void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& what);

// The second half, for a file another library wrote and closed at `tmp` (result.h5
// through HDF5): syncs `tmp`, renames it over `path`, syncs the directory (best
// effort). Throws AtomicFileError, leaving `tmp` for its writer to remove.
void commit_file_atomically(const std::string& tmp, const std::string& path, const std::string& what);

}  // namespace tube
