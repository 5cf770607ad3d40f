#include "io/checkpoint_file.hpp"

#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>

namespace tube {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error("checkpoint '" + path + "': " + what);
}

std::string errno_text(int err) { return std::strerror(err); }

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kCrcTable = make_crc_table();

void put_u32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) out.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
std::uint64_t get_le(const std::string& s, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int k = 0; k < bytes; ++k)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s[at + k])) << (8 * k);
  return v;
}

}  // namespace

std::uint32_t crc32(const void* data, std::size_t size) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint32_t c = 0xffffffffu;
  for (std::size_t i = 0; i < size; ++i) c = kCrcTable[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

void write_checkpoint_file(const std::string& path, const CheckpointSections& sections) {
  if (path.empty()) throw std::runtime_error("checkpoint: empty path");
  constexpr std::size_t kMax32 = std::numeric_limits<std::uint32_t>::max();
  if (sections.size() > kMax32) fail(path, "too many sections");
  std::size_t total = sizeof kCheckpointMagic + 8 + 4;
  for (const auto& [name, data] : sections) {
    if (name.size() > kMax32) fail(path, "section name longer than 4 GiB");
    total += 12 + name.size() + data.size();
  }
  std::string buf;
  buf.reserve(total);
  buf.append(kCheckpointMagic, sizeof kCheckpointMagic);
  put_u32(buf, kCheckpointFormatVersion);
  put_u32(buf, static_cast<std::uint32_t>(sections.size()));
  for (const auto& [name, data] : sections) {
    put_u32(buf, static_cast<std::uint32_t>(name.size()));
    buf += name;
    put_u64(buf, data.size());
    buf += data;
  }
  put_u32(buf, crc32(buf.data(), buf.size()));

  write_file_atomically(path, buf, "checkpoint");
}

CheckpointSections read_checkpoint_file(const std::string& path) {
  std::string buf;
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(path, "cannot open: " + errno_text(errno));
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode))
      buf.reserve(static_cast<std::size_t>(st.st_size));
    char chunk[1 << 16];
    for (;;) {
      const ssize_t n = ::read(fd, chunk, sizeof chunk);
      if (n == 0) break;
      if (n < 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd);
        fail(path, "cannot read: " + errno_text(err));
      }
      buf.append(chunk, static_cast<std::size_t>(n));
    }
    ::close(fd);
  }

  const std::size_t size = buf.size();
  if (size < sizeof kCheckpointMagic ||
      std::memcmp(buf.data(), kCheckpointMagic, sizeof kCheckpointMagic) != 0)
    fail(path, "not a tube-dem checkpoint (no TUBECKPT magic)");
  std::size_t at = sizeof kCheckpointMagic;
  if (size - at < 8) fail(path, "truncated in the header (" + std::to_string(size) + " bytes)");
  const auto version = static_cast<std::uint32_t>(get_le(buf, at, 4));
  if (version != kCheckpointFormatVersion)
    fail(path, "format version " + std::to_string(version) + " not supported (this build reads " +
                   std::to_string(kCheckpointFormatVersion) + ")");
  const auto count = static_cast<std::uint32_t>(get_le(buf, at + 4, 4));
  at += 8;

  CheckpointSections out;
  // Each section takes at least 12 bytes: no more than that many are reserved
  // (an absurd count fails below, at the first section past the end).
  out.reserve(std::min<std::size_t>(count, (size - at) / 12));
  for (std::uint32_t s = 0; s < count; ++s) {
    const std::string where =
        "truncated at section " + std::to_string(s) + " of " + std::to_string(count);
    if (size - at < 4) fail(path, where + " (name length)");
    const std::uint64_t nlen = get_le(buf, at, 4);
    at += 4;
    if (nlen > size - at)
      fail(path, where + ": name length " + std::to_string(nlen) + " past the end");
    std::string name = buf.substr(at, nlen);
    at += nlen;
    if (size - at < 8) fail(path, where + " ('" + name + "', data length)");
    const std::uint64_t dlen = get_le(buf, at, 8);
    at += 8;
    if (dlen > size - at)
      fail(path, where + " ('" + name + "'): data length " + std::to_string(dlen) + " but " +
                     std::to_string(size - at) + " bytes left");
    out.emplace_back(std::move(name), buf.substr(at, dlen));
    at += dlen;
  }
  if (size - at < 4) fail(path, "truncated: no checksum after the last section");
  if (size - at > 4)
    fail(path, std::to_string(size - at - 4) + " unexpected bytes after the checksum");
  const auto stored = static_cast<std::uint32_t>(get_le(buf, at, 4));
  if (crc32(buf.data(), at) != stored) fail(path, "checksum mismatch (the file is corrupt)");
  return out;
}

}  // namespace tube
