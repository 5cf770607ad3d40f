// Thin RAII wrappers over the HDF5 C library (1.10): files, groups, datasets,
// dataspaces, attributes. Every handle closes itself; every failure becomes a
// std::runtime_error that names the object ("file.h5:/group/dataset") and carries
// HDF5's own description of what went wrong. HDF5's automatic printing of its
// error stack to stderr is switched off: the exception is the one report.
//
// Only what result.h5 needs is wrapped: contiguous datasets of a few numeric
// element types, scalar numeric and string attributes, and link listing in
// creation order. Anything else can use id() with the C API directly.
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace tube::h5 {

// Switches off HDF5's automatic error printing (process-wide in Debian's serial
// build, per thread in thread-safe builds). Called by File's factories, so users of
// this header never need to call it themselves.
//
// The serial HDF5 library is not thread-safe: all HDF5 use in a process must come
// from one thread at a time. The engine runs one run per process and writes its
// result from the driver thread, so no locking is done here.
void silence_errors();

// Throws std::runtime_error "HDF5: <what> '<path>': <innermost HDF5 message>".
[[noreturn]] void fail(const std::string& what, const std::string& path);

// Element types that can be stored in datasets and numeric attributes. The file
// type is fixed little-endian so files are the same bytes on every machine; the
// memory type is the native one (HDF5 converts, a no-op on x86/ARM).
template <class T>
struct Element;
template <>
struct Element<double> {
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static hid_t file() { return H5T_IEEE_F64LE; }
};
template <>
struct Element<float> {
  static hid_t memory() { return H5T_NATIVE_FLOAT; }
  static hid_t file() { return H5T_IEEE_F32LE; }
};
template <>
struct Element<std::int64_t> {
  static hid_t memory() { return H5T_NATIVE_INT64; }
  static hid_t file() { return H5T_STD_I64LE; }
};
template <>
struct Element<std::int32_t> {
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static hid_t file() { return H5T_STD_I32LE; }
};
template <>
struct Element<std::int8_t> {
  static hid_t memory() { return H5T_NATIVE_INT8; }
  static hid_t file() { return H5T_STD_I8LE; }
};

// Owner of one HDF5 identifier. Move-only; closes in the destructor (errors on
// close are ignored there; File::close() reports them).
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);

  Handle() = default;
  // Takes ownership of `id`; throws (naming `what` and `path`) when id < 0, so a
  // failed H5*open/create never produces a live-looking handle.
  Handle(hid_t id, Closer close, const std::string& what, std::string path);
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept;
  Handle& operator=(Handle&& other) noexcept;
  ~Handle();

  hid_t id() const { return id_; }
  bool valid() const { return id_ >= 0; }
  // "file.h5:/group/name", for messages.
  const std::string& path() const { return path_; }

  // Closes now and reports a failure (the destructor cannot).
  void close();

 private:
  void reset() noexcept;

  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
  std::string path_;
};

// Dataspace: the shape of a dataset or attribute.
class Dataspace : public Handle {
 public:
  using Handle::Handle;
  static Dataspace scalar();
  static Dataspace simple(std::span<const hsize_t> dims);
  // Takes ownership of an existing dataspace id (from H5Dget_space and friends);
  // `path` is the object it describes.
  Dataspace(hid_t id, std::string path);

  std::vector<hsize_t> dims() const;
  hssize_t element_count() const;
};

// Anything that can carry attributes: groups, datasets (and the file's root group).
class Object : public Handle {
 public:
  using Handle::Handle;

  bool has_attribute(const std::string& name) const;
  std::vector<std::string> attribute_names() const;  // in name order
  // H5T_STRING, H5T_INTEGER, H5T_FLOAT, ...; throws when the attribute is missing.
  H5T_class_t attribute_class(const std::string& name) const;
  // Writers replace an attribute of the same name. Strings are stored as
  // fixed-length UTF-8 of their exact size (readers of any HDF5 binding accept
  // them); attributes larger than 64 KiB need the 1.8 file format that File uses.
  void set_attribute(const std::string& name, const std::string& value) const;
  void set_attribute(const std::string& name, const char* value) const {
    set_attribute(name, std::string(value));
  }
  void set_attribute(const std::string& name, double value) const;
  void set_attribute(const std::string& name, std::int64_t value) const;
  // Readers throw when the attribute is missing or of the wrong class. Strings may
  // be fixed- or variable-length (files written by h5py use the latter).
  std::string string_attribute(const std::string& name) const;
  double double_attribute(const std::string& name) const;
  std::int64_t int_attribute(const std::string& name) const;

 private:
  template <class T>
  void set_numeric_attribute(const std::string& name, T value) const;
  template <class T>
  T numeric_attribute(const std::string& name) const;
  Handle create_attribute(const std::string& name, hid_t type, const Dataspace& space) const;
  Handle open_attribute(const std::string& name) const;
};

// What a dataset's elements are, as stored in the file.
struct ElementType {
  H5T_class_t cls = H5T_NO_CLASS;  // H5T_INTEGER, H5T_FLOAT, ...
  std::size_t size = 0;            // bytes per element
  bool is_signed = true;           // integers only
};

class Dataset : public Object {
 public:
  using Object::Object;

  std::vector<hsize_t> dims() const;
  ElementType element_type() const;

  // Reads the whole dataset, converting to T. `expected_rank` is checked when >= 0.
  template <class T>
  std::vector<T> read(std::vector<hsize_t>* dims_out = nullptr, int expected_rank = -1) const;
};

class Group : public Object {
 public:
  using Object::Object;

  // Children are listed in creation order, so /history keeps its column order.
  Group create_group(const std::string& name) const;
  Group open_group(const std::string& name) const;
  bool contains(const std::string& name) const;
  // Names of the direct children, in creation order (name order for groups that
  // were not created by create_group and do not track it).
  std::vector<std::string> members() const;

  // Creates a contiguous dataset of shape `dims` (row-major) holding `data`.
  template <class T>
  Dataset write(const std::string& name, std::span<const T> data,
                std::span<const hsize_t> dims) const;
  // 1-D convenience.
  template <class T>
  Dataset write(const std::string& name, const std::vector<T>& data) const {
    const hsize_t n = data.size();
    return write<T>(name, std::span<const T>(data), std::span<const hsize_t>(&n, 1));
  }
  Dataset open_dataset(const std::string& name) const;

  // The path of a child, for messages.
  std::string child_path(const std::string& name) const;
};

class File {
 public:
  // Creates (truncating) a file for writing.
  static File create(const std::string& path);
  // Opens an existing file read-only; throws naming the path when it is missing,
  // not HDF5, or damaged (truncated files are refused by HDF5's end-of-file check).
  static File open_read_only(const std::string& path);

  const std::string& path() const { return path_; }
  const Group& root() const { return root_; }
  // Flushes and closes, reporting failures. Later calls do nothing.
  void close();

 private:
  File(Handle file, std::string path);

  std::string path_;
  Handle file_;
  Group root_;  // declared after file_: destroyed (closed) first
};

}  // namespace tube::h5
