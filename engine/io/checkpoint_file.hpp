// Checkpoint files: a small binary container of named byte sections (the World's
// state blob, and whatever a run driver needs to resume). It knows nothing of
// what the sections hold.
//
// Layout (integers little-endian):
//
//   "TUBECKPT"                      8 bytes, magic
//   u32 format version              kCheckpointFormatVersion
//   u32 section count
//   per section:
//     u32 name length, name bytes
//     u64 data length, data bytes
//   u32 CRC-32 (IEEE 802.3, as zlib.crc32) of every byte before it
//
// A checkpoint is complete or absent: it is written to `path + ".tmp"`, synced,
// renamed over `path`, and the directory synced, so a run killed while writing
// leaves the previous checkpoint in place (and at worst a stale .tmp, which is
// never read and is overwritten by the next write).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace tube {

inline constexpr char kCheckpointMagic[8] = {'T', 'U', 'B', 'E', 'C', 'K', 'P', 'T'};
inline constexpr std::uint32_t kCheckpointFormatVersion = 1;

// (name, bytes) in file order; names may repeat and bytes may hold zeros.
using CheckpointSections = std::vector<std::pair<std::string, std::string>>;

// Writes atomically (see above). Throws std::runtime_error naming the path on
// any I/O failure; `path` is then untouched and the .tmp removed.
void write_checkpoint_file(const std::string& path, const CheckpointSections& sections);

// Reads and checks a whole checkpoint: magic, version, every length against the
// bytes present, no trailing bytes, and the checksum. Every failure is a
// std::runtime_error "checkpoint '<path>': <what is wrong>".
CheckpointSections read_checkpoint_file(const std::string& path);

// CRC-32 (IEEE 802.3, reflected, init and final xor 0xffffffff) of `size` bytes.
std::uint32_t crc32(const void* data, std::size_t size);

}  // namespace tube
