// The byte archive of World checkpoints (world/checkpoint.cpp): one function
// template per field list serves both directions, writing through Saver and
// reading through Loader, so the writer and the reader cannot drift apart.
// Integers little-endian, doubles as their IEEE bits, vectors as a u64 count
// then the elements field by field, strings as a u64 length then bytes; no
// padding, so equal states give equal bytes. Internal to world/.
//
// Eigen's fixed-size types declare copy constructors, so Vec3, Quat and the
// contact structs holding them are NOT trivially copyable: everything is written
// field by field (which also keeps padding bytes out of the blob).
#pragma once

#include <algorithm>
#include <bit>
#include <concepts>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "core/types.hpp"

namespace tube::world_archive {

[[noreturn]] inline void bad_blob(const std::string& what) {
  throw std::runtime_error("world state: " + what);
}

// --- the two directions of one field list -------------------------------------

template <class T>
concept Integer = std::is_integral_v<T> && !std::same_as<T, bool>;
template <class T>
concept Enum = std::is_enum_v<T>;
template <class T>
concept Record = std::is_class_v<T>;  // a struct with a field list below
// S is T, or const T (the saving direction).
template <class S, class T>
concept Is = std::same_as<std::remove_const_t<S>, T>;

// Appends values to a byte string.
class Saver {
 public:
  std::string bytes;
  std::uint32_t version = 0;  // of the layout written (set by the writer)

  template <Integer T>
  void io(const T& v) {
    const std::uint64_t u = static_cast<std::make_unsigned_t<T>>(v);
    for (std::size_t k = 0; k < sizeof(T); ++k)
      bytes.push_back(static_cast<char>((u >> (8 * k)) & 0xff));
  }
  void io(const bool& v) { io(static_cast<std::uint8_t>(v ? 1 : 0)); }
  void io(const double& v) { io(std::bit_cast<std::uint64_t>(v)); }
  template <Enum E>
  void io(const E& v) {
    io(static_cast<std::underlying_type_t<E>>(v));
  }
  void io(const Vec3& v) {
    for (int k = 0; k < 3; ++k) io(v[k]);
  }
  void io(const Quat& q) {
    io(q.w());
    io(q.x());
    io(q.y());
    io(q.z());
  }
  void io(const std::string& s) {
    io(static_cast<std::uint64_t>(s.size()));
    bytes += s;
  }
  template <class T>
  void io(const std::vector<T>& v) {
    io(static_cast<std::uint64_t>(v.size()));
    for (const T& e : v) io(e);
  }
  template <Record T>
  void io(const T& s) {
    fields(*this, s);
  }
  // The element count of a vector whose elements the caller writes.
  template <class T>
  void size(const std::vector<T>& v) {
    io(static_cast<std::uint64_t>(v.size()));
  }
  void tag(const char* name) { io(std::string(name)); }
};

// Reads values back, never past the end; a count larger than the bytes left is
// an error, and vectors grow only as their elements are read, so a corrupt
// count cannot allocate more than about the blob's size.
class Loader {
 public:
  Loader(const std::string& b, std::size_t start) : bytes_(b), at_(start) {}
  std::uint32_t version = 0;  // of the layout read (set by the reader)

  template <Integer T>
  void io(T& v) {
    need(sizeof(T));
    std::uint64_t u = 0;
    for (std::size_t k = 0; k < sizeof(T); ++k)
      u |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[at_ + k])) << (8 * k);
    at_ += sizeof(T);
    v = static_cast<T>(static_cast<std::make_unsigned_t<T>>(u));
  }
  void io(bool& v) {
    std::uint8_t u = 0;
    io(u);
    if (u > 1) bad_blob("corrupt flag in '" + group_ + "'");
    v = u == 1;
  }
  void io(double& v) {
    std::uint64_t u = 0;
    io(u);
    v = std::bit_cast<double>(u);
  }
  template <Enum E>
  void io(E& v) {
    std::underlying_type_t<E> u{};
    io(u);
    v = static_cast<E>(u);
  }
  void io(Vec3& v) {
    for (int k = 0; k < 3; ++k) io(v[k]);
  }
  void io(Quat& q) {
    double w = 0, x = 0, y = 0, z = 0;
    io(w);
    io(x);
    io(y);
    io(z);
    q = Quat(w, x, y, z);
  }
  void io(std::string& s) {
    const std::size_t n = count();
    s.assign(bytes_, at_, n);
    at_ += n;
  }
  template <class T>
  void io(std::vector<T>& v) {
    const std::size_t n = count();
    v.clear();
    // No more reserved than the bytes left can hold: a corrupt count fails at
    // the end of the data instead of allocating it.
    v.reserve(std::min(n, left() / sizeof(T)));
    for (std::size_t k = 0; k < n; ++k) {
      T e{};
      io(e);
      v.push_back(std::move(e));
    }
  }
  template <Record T>
  void io(T& s) {
    fields(*this, s);
  }
  // For elements of plain doubles, sizeof(T) bytes each (checked in state()).
  template <class T>
  void size(std::vector<T>& v) {
    const std::size_t n = count();
    if (n > left() / sizeof(T)) bad_blob("truncated blob (in group '" + group_ + "')");
    v.resize(n);
  }
  void tag(const char* name) {
    std::string t;
    io(t);
    if (t != name)
      bad_blob("corrupt blob: expected group '" + std::string(name) + "' after '" + group_ + "'");
    group_ = name;
  }
  bool at_end() const { return at_ == bytes_.size(); }

 private:
  std::size_t left() const { return bytes_.size() - at_; }
  void need(std::size_t n) const {
    if (left() < n) bad_blob("truncated blob (in group '" + group_ + "')");
  }
  std::size_t count() {
    std::uint64_t n = 0;
    io(n);
    if (n > left())
      bad_blob("truncated or corrupt blob: a length of " + std::to_string(n) + " with " +
               std::to_string(left()) + " bytes left (in group '" + group_ + "')");
    return static_cast<std::size_t>(n);
  }

  const std::string& bytes_;
  std::size_t at_ = 0;
  std::string group_ = "header";
};

// FNV-1a 64 over the structure a checkpoint must agree on.
class StructureHash {
 public:
  template <std::integral T>
  void add(T v) {
    auto u = static_cast<std::uint64_t>(v);
    for (int k = 0; k < 8; ++k) byte((u >> (8 * k)) & 0xff);
  }
  void add(double d) { add(std::bit_cast<std::uint64_t>(d)); }
  void add(const Vec3& v) {
    for (int k = 0; k < 3; ++k) add(v[k]);
  }
  void add(const std::string& s) {
    add(s.size());
    for (char c : s) byte(static_cast<unsigned char>(c));
  }
  std::uint64_t value() const { return h_; }

 private:
  void byte(std::uint64_t b) {
    h_ ^= b;
    h_ *= 1099511628211ull;
  }
  std::uint64_t h_ = 1469598103934665603ull;
};

}  // namespace tube::world_archive
