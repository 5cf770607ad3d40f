// The checkpoint a resumed attempt may start from, in a run folder (server/executor.hpp).
// The engine writes `checkpoint` before it prints the line that says so, and the rows
// before that line may not be stored yet: a server killed in between would resume past
// rows it never stored (a gap in the history). So the executor keeps a second name,
// `checkpoint.committed`, linked to the checkpoint once the rows before it are
// committed, and a resume starts from that one. Run folders of servers before this
// scheme (no marker file) resume from `checkpoint` as they always did.
#pragma once

#include <filesystem>

namespace tube::server {

// The marker file of a run folder that follows this scheme (written before each attempt).
constexpr const char* kCommitMarker = "checkpoints-committed";

// Whether a checkpoint to resume from is there (then as `checkpoint`, the committed one).
bool resumable_checkpoint(const std::filesystem::path& dir);

// The engine's current checkpoint is the one to resume from (its rows are stored).
void commit_checkpoint(const std::filesystem::path& dir);

}  // namespace tube::server
