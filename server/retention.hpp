// Disk use and retention of runs: the per-user quota (--max-disk-per-user) and the
// admin's `dem-server prune`.
//
// prune deletes the finished runs (succeeded, failed, canceled) that finished more
// than DAYS days ago, their rows and their folders, and run folders that no run owns
// (left by a crash between a delete's two steps) untouched as long. It works on a stopped server's
// data folder: it takes the folder's lock (data_lock.hpp), so it refuses while a
// server runs there, naming it (stopping is cheap: running runs resume from their
// checkpoints at the next start). A deposition that a run not being pruned names as
// its sample is kept, and said so.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "store.hpp"

namespace tube::server {

// Bytes of the regular files below `dir` (0 when it does not exist).
std::uint64_t folder_bytes(const std::filesystem::path& dir);

// Bytes of the run folders (runs_dir/<id>) of `owner`'s runs.
std::uint64_t owner_disk_bytes(Store& store, const std::filesystem::path& runs_dir, const std::string& owner);

// "1.5 GiB", "12 KiB", "800 B".
std::string human_bytes(std::uint64_t n);

// `dem-server prune --data DIR --older-than DAYS [--dry-run]`; args without "prune".
// Prints what it deletes (or would) on stdout; returns the exit code.
int prune_command(const std::vector<std::string>& args);

}  // namespace tube::server
