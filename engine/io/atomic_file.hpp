// Whole-file writes that are complete or absent: the bytes go to `path + ".tmp"`,
// which is synced, renamed over `path` (atomic on POSIX: readers see the old file
// or the new one) and the directory synced so that the rename is durable.
#pragma once

#include <string>
#include <string_view>

namespace tube {

// Throws std::runtime_error "<what> '<path>': <reason>" on any I/O failure; `path`
// is then untouched and the .tmp removed (unless it was not ours to remove: a
// .tmp that could not even be created is left alone).
void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& what);

}  // namespace tube
