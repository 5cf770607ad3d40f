#include "run_checkpoint.hpp"

namespace tube::server {

namespace fs = std::filesystem;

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

void commit_checkpoint(const fs::path& dir) {
  const fs::path tmp = dir / "checkpoint.committed.tmp";
  std::error_code ec;
  fs::remove(tmp, ec);
  fs::create_hard_link(dir / "checkpoint", tmp, ec);  // the same file: the engine renames a new one over its name
  if (!ec) fs::rename(tmp, dir / "checkpoint.committed", ec);
}

}  // namespace tube::server
