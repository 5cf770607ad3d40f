#include "io/hdf5.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace tube::h5 {

namespace {

// Collects the descriptions on HDF5's error stack, outermost (the API call) first.
herr_t collect_error(unsigned /*n*/, const H5E_error2_t* e, void* out) {
  if (e->desc != nullptr && e->desc[0] != '\0') {
    static_cast<std::vector<std::string>*>(out)->emplace_back(e->desc);
  }
  return 0;
}

// Property lists are handles too; a small helper keeps their creation checked.
Handle make_plist(hid_t cls, const std::string& path) {
  return Handle(H5Pcreate(cls), H5Pclose, "cannot create property list for", path);
}

void check(herr_t status, const std::string& what, const std::string& path) {
  if (status < 0) fail(what, path);
}

std::string join_path(const std::string& parent, const std::string& name) {
  if (!parent.empty() && parent.back() == '/') return parent + name;
  return parent + "/" + name;
}

}  // namespace

void silence_errors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

void fail(const std::string& what, const std::string& path) {
  std::vector<std::string> stack;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect_error, &stack);
  H5Eclear2(H5E_DEFAULT);
  std::string msg = "HDF5: " + what + " '" + path + "'";
  // The outermost entry says what the API call was doing ("unable to open file"),
  // the innermost why ("truncated file: eof = ..."); the middle is library plumbing.
  if (!stack.empty()) msg += ": " + stack.front();
  if (stack.size() > 1 && stack.back() != stack.front()) msg += ": " + stack.back();
  throw std::runtime_error(msg);
}

// ---------------------------------------------------------------- Handle

Handle::Handle(hid_t id, Closer close, const std::string& what, std::string path)
    : id_(id), close_(close), path_(std::move(path)) {
  if (id_ < 0) fail(what, path_);
}

Handle::Handle(Handle&& other) noexcept
    : id_(std::exchange(other.id_, H5I_INVALID_HID)),
      close_(other.close_),
      path_(std::move(other.path_)) {}

Handle& Handle::operator=(Handle&& other) noexcept {
  if (this != &other) {
    reset();
    id_ = std::exchange(other.id_, H5I_INVALID_HID);
    close_ = other.close_;
    path_ = std::move(other.path_);
  }
  return *this;
}

Handle::~Handle() { reset(); }

void Handle::reset() noexcept {
  if (id_ >= 0 && close_ != nullptr) close_(id_);
  id_ = H5I_INVALID_HID;
}

void Handle::close() {
  if (id_ < 0) return;
  const hid_t id = std::exchange(id_, H5I_INVALID_HID);
  if (close_ != nullptr) check(close_(id), "cannot close", path_);
}

// ---------------------------------------------------------------- Dataspace

Dataspace::Dataspace(hid_t id, std::string path)
    : Handle(id, H5Sclose, "cannot get dataspace of", std::move(path)) {}

Dataspace Dataspace::scalar() {
  return Dataspace(H5Screate(H5S_SCALAR), H5Sclose, "cannot create scalar dataspace", "");
}

Dataspace Dataspace::simple(std::span<const hsize_t> dims) {
  return Dataspace(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                   "cannot create dataspace", "");
}

std::vector<hsize_t> Dataspace::dims() const {
  const int rank = H5Sget_simple_extent_ndims(id());
  if (rank < 0) fail("cannot get rank of", path());
  std::vector<hsize_t> d(static_cast<std::size_t>(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(id(), d.data(), nullptr) < 0) {
    fail("cannot get dimensions of", path());
  }
  return d;
}

hssize_t Dataspace::element_count() const {
  const hssize_t n = H5Sget_simple_extent_npoints(id());
  if (n < 0) fail("cannot count elements of", path());
  return n;
}

// ---------------------------------------------------------------- Object (attributes)

bool Object::has_attribute(const std::string& name) const {
  const htri_t e = H5Aexists(id(), name.c_str());
  if (e < 0) fail("cannot look up attribute '" + name + "' of", path());
  return e > 0;
}

std::vector<std::string> Object::attribute_names() const {
  std::vector<std::string> names;
  auto cb = [](hid_t, const char* name, const H5A_info_t*, void* out) -> herr_t {
    static_cast<std::vector<std::string>*>(out)->emplace_back(name);
    return 0;
  };
  hsize_t idx = 0;
  check(H5Aiterate2(id(), H5_INDEX_NAME, H5_ITER_INC, &idx, cb, &names),
        "cannot list attributes of", path());
  return names;
}

H5T_class_t Object::attribute_class(const std::string& name) const {
  const Handle attr = open_attribute(name);
  const Handle type(H5Aget_type(attr.id()), H5Tclose,
                    "cannot get type of attribute '" + name + "' of", path());
  return H5Tget_class(type.id());
}

Handle Object::create_attribute(const std::string& name, hid_t type, const Dataspace& space) const {
  // "Set" semantics: a second write replaces the value rather than failing.
  if (has_attribute(name)) {
    check(H5Adelete(id(), name.c_str()), "cannot replace attribute '" + name + "' of", path());
  }
  return Handle(H5Acreate2(id(), name.c_str(), type, space.id(), H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, "cannot create attribute '" + name + "' of", path());
}

Handle Object::open_attribute(const std::string& name) const {
  if (!has_attribute(name)) {
    throw std::runtime_error("HDF5: missing attribute '" + name + "' of '" + path() + "'");
  }
  return Handle(H5Aopen(id(), name.c_str(), H5P_DEFAULT), H5Aclose,
                "cannot open attribute '" + name + "' of", path());
}

void Object::set_attribute(const std::string& name, const std::string& value) const {
  const std::string where = "attribute '" + name + "' of";
  // Fixed length, NUL-terminated: the size includes the terminator, so an empty
  // string is still a valid (size 1) type.
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type for", path());
  check(H5Tset_size(type.id(), value.size() + 1), "cannot size string " + where, path());
  check(H5Tset_strpad(type.id(), H5T_STR_NULLTERM), "cannot set padding of " + where, path());
  check(H5Tset_cset(type.id(), H5T_CSET_UTF8), "cannot set charset of " + where, path());
  const Handle attr = create_attribute(name, type.id(), Dataspace::scalar());
  check(H5Awrite(attr.id(), type.id(), value.c_str()), "cannot write " + where, path());
}

std::string Object::string_attribute(const std::string& name) const {
  const std::string where = "attribute '" + name + "' of";
  const Handle attr = open_attribute(name);
  const Handle type(H5Aget_type(attr.id()), H5Tclose, "cannot get type of " + where, path());
  const Dataspace space(H5Aget_space(attr.id()), path());
  if (H5Tget_class(type.id()) != H5T_STRING || space.element_count() != 1) {
    throw std::runtime_error("HDF5: " + where + " '" + path() + "' is not a single string");
  }
  const htri_t variable = H5Tis_variable_str(type.id());
  if (variable < 0) fail("cannot inspect type of " + where, path());
  if (variable > 0) {
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose, "cannot create string type for", path());
    check(H5Tset_size(mem.id(), H5T_VARIABLE), "cannot size string " + where, path());
    char* text = nullptr;
    check(H5Aread(attr.id(), mem.id(), &text), "cannot read " + where, path());
    std::string out = text != nullptr ? text : "";
    H5free_memory(text);
    return out;
  }
  // Fixed length: read the raw bytes with the file's own type and stop at the
  // first NUL (NULLTERM and NULLPAD both end there; SPACEPAD keeps its spaces).
  const std::size_t size = H5Tget_size(type.id());
  if (size == 0) fail("cannot get size of " + where, path());
  std::string buf(size, '\0');
  check(H5Aread(attr.id(), type.id(), buf.data()), "cannot read " + where, path());
  buf.resize(std::min(buf.find('\0'), buf.size()));
  return buf;
}

template <class T>
void Object::set_numeric_attribute(const std::string& name, T value) const {
  const Handle attr = create_attribute(name, Element<T>::file(), Dataspace::scalar());
  check(H5Awrite(attr.id(), Element<T>::memory(), &value),
        "cannot write attribute '" + name + "' of", path());
}

template <class T>
T Object::numeric_attribute(const std::string& name) const {
  const std::string where = "attribute '" + name + "' of";
  const Handle attr = open_attribute(name);
  const Handle type(H5Aget_type(attr.id()), H5Tclose, "cannot get type of " + where, path());
  const Dataspace space(H5Aget_space(attr.id()), path());
  const H5T_class_t cls = H5Tget_class(type.id());
  // Integers read as doubles exactly enough for attributes like `step`; a float
  // never silently truncates into an integer.
  const bool ok = cls == H5T_INTEGER || (std::is_floating_point_v<T> && cls == H5T_FLOAT);
  if (!ok || space.element_count() != 1) {
    throw std::runtime_error("HDF5: " + where + " '" + path() + "' is not a single " +
                             (std::is_floating_point_v<T> ? "number" : "integer"));
  }
  T value{};
  check(H5Aread(attr.id(), Element<T>::memory(), &value), "cannot read " + where, path());
  return value;
}

void Object::set_attribute(const std::string& name, double value) const {
  set_numeric_attribute(name, value);
}
void Object::set_attribute(const std::string& name, std::int64_t value) const {
  set_numeric_attribute(name, value);
}
double Object::double_attribute(const std::string& name) const {
  return numeric_attribute<double>(name);
}
std::int64_t Object::int_attribute(const std::string& name) const {
  return numeric_attribute<std::int64_t>(name);
}

// ---------------------------------------------------------------- Dataset

std::vector<hsize_t> Dataset::dims() const { return Dataspace(H5Dget_space(id()), path()).dims(); }

ElementType Dataset::element_type() const {
  const Handle type(H5Dget_type(id()), H5Tclose, "cannot get type of", path());
  ElementType t;
  t.cls = H5Tget_class(type.id());
  t.size = H5Tget_size(type.id());
  if (t.cls == H5T_NO_CLASS || t.size == 0) fail("cannot inspect type of", path());
  if (t.cls == H5T_INTEGER) {
    const H5T_sign_t sign = H5Tget_sign(type.id());
    if (sign == H5T_SGN_ERROR) fail("cannot get sign of", path());
    t.is_signed = sign != H5T_SGN_NONE;
  }
  return t;
}

template <class T>
std::vector<T> Dataset::read(std::vector<hsize_t>* dims_out, int expected_rank) const {
  const Dataspace space(H5Dget_space(id()), path());
  const std::vector<hsize_t> d = space.dims();
  if (expected_rank >= 0 && static_cast<int>(d.size()) != expected_rank) {
    throw std::runtime_error("HDF5: dataset '" + path() + "' has rank " + std::to_string(d.size()) +
                             ", expected " + std::to_string(expected_rank));
  }
  const Handle type(H5Dget_type(id()), H5Tclose, "cannot get type of", path());
  const H5T_class_t want = std::is_floating_point_v<T> ? H5T_FLOAT : H5T_INTEGER;
  if (H5Tget_class(type.id()) != want) {
    throw std::runtime_error("HDF5: dataset '" + path() + "' is not of " +
                             (want == H5T_FLOAT ? "floating-point" : "integer") + " type");
  }
  std::vector<T> data(static_cast<std::size_t>(space.element_count()));
  // Zero-length datasets have no storage to read (and data() may be null).
  if (!data.empty()) {
    check(H5Dread(id(), Element<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
          "cannot read dataset", path());
  }
  if (dims_out != nullptr) *dims_out = d;
  return data;
}

// ---------------------------------------------------------------- Group

std::string Group::child_path(const std::string& name) const { return join_path(path(), name); }

Group Group::create_group(const std::string& name) const {
  const std::string p = child_path(name);
  const Handle gcpl = make_plist(H5P_GROUP_CREATE, p);
  check(H5Pset_link_creation_order(gcpl.id(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "cannot track creation order of", p);
  return Group(H5Gcreate2(id(), name.c_str(), H5P_DEFAULT, gcpl.id(), H5P_DEFAULT), H5Gclose,
               "cannot create group", p);
}

Group Group::open_group(const std::string& name) const {
  const std::string p = child_path(name);
  if (!contains(name)) throw std::runtime_error("HDF5: missing group '" + p + "'");
  return Group(H5Gopen2(id(), name.c_str(), H5P_DEFAULT), H5Gclose, "cannot open group", p);
}

bool Group::contains(const std::string& name) const {
  const htri_t e = H5Lexists(id(), name.c_str(), H5P_DEFAULT);
  if (e < 0) fail("cannot look up", child_path(name));
  return e > 0;
}

std::vector<std::string> Group::members() const {
  const Handle gcpl(H5Gget_create_plist(id()), H5Pclose, "cannot get properties of", path());
  unsigned flags = 0;
  check(H5Pget_link_creation_order(gcpl.id(), &flags), "cannot get creation order of", path());
  const H5_index_t index = (flags & H5P_CRT_ORDER_INDEXED) ? H5_INDEX_CRT_ORDER : H5_INDEX_NAME;

  std::vector<std::string> names;
  auto cb = [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
    static_cast<std::vector<std::string>*>(out)->emplace_back(name);
    return 0;
  };
  hsize_t idx = 0;
  check(H5Literate(id(), index, H5_ITER_INC, &idx, cb, &names), "cannot list members of", path());
  return names;
}

template <class T>
Dataset Group::write(const std::string& name, std::span<const T> data,
                     std::span<const hsize_t> dims) const {
  const std::string p = child_path(name);
  hsize_t count = 1;
  for (hsize_t d : dims) count *= d;
  if (count != data.size()) {
    throw std::invalid_argument("HDF5: dataset '" + p + "': " + std::to_string(data.size()) +
                                " values do not fill its shape (" + std::to_string(count) + ")");
  }
  const Dataspace space = Dataspace::simple(dims);
  Dataset ds(H5Dcreate2(id(), name.c_str(), Element<T>::file(), space.id(), H5P_DEFAULT,
                        H5P_DEFAULT, H5P_DEFAULT),
             H5Dclose, "cannot create dataset", p);
  if (count > 0) {
    check(H5Dwrite(ds.id(), Element<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
          "cannot write dataset", p);
  }
  return ds;
}

Dataset Group::open_dataset(const std::string& name) const {
  const std::string p = child_path(name);
  if (!contains(name)) throw std::runtime_error("HDF5: missing dataset '" + p + "'");
  return Dataset(H5Dopen2(id(), name.c_str(), H5P_DEFAULT), H5Dclose, "cannot open dataset", p);
}

// The element types result.h5 uses.
#define TUBE_H5_INSTANTIATE(T)                                                \
  template std::vector<T> Dataset::read<T>(std::vector<hsize_t>*, int) const; \
  template Dataset Group::write<T>(const std::string&, std::span<const T>,    \
                                   std::span<const hsize_t>) const;
TUBE_H5_INSTANTIATE(double)
TUBE_H5_INSTANTIATE(float)
TUBE_H5_INSTANTIATE(std::int64_t)
TUBE_H5_INSTANTIATE(std::int32_t)
TUBE_H5_INSTANTIATE(std::int8_t)
#undef TUBE_H5_INSTANTIATE

// ---------------------------------------------------------------- File

namespace {

// File access properties shared by writers and readers.
Handle file_access(const std::string& path) {
  Handle fapl = make_plist(H5P_FILE_ACCESS, path);
  // The 1.8 object format: readable by every HDF5 since 1.8 (h5py, MATLAB, ...),
  // and it stores attributes over 64 KiB (a long spec or summary) densely where
  // the 1.0 format refuses them.
  check(H5Pset_libver_bounds(fapl.id(), H5F_LIBVER_V18, H5F_LIBVER_V18),
        "cannot set format version for", path);
  // STRONG: closing the file closes any object still open in it, so a close
  // really flushes everything before the writer fsyncs and renames.
  check(H5Pset_fclose_degree(fapl.id(), H5F_CLOSE_STRONG), "cannot set close degree for", path);
  return fapl;
}

}  // namespace

File::File(Handle file, std::string path)
    : path_(std::move(path)),
      file_(std::move(file)),
      root_(H5Gopen2(file_.id(), "/", H5P_DEFAULT), H5Gclose, "cannot open root group of",
            path_ + ":/") {}

File File::create(const std::string& path) {
  silence_errors();
  const Handle fapl = file_access(path);
  // The root group keeps creation order too (a file's creation properties are
  // group creation properties for its root).
  const Handle fcpl = make_plist(H5P_FILE_CREATE, path);
  check(H5Pset_link_creation_order(fcpl.id(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "cannot track creation order of", path);
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.id(), fapl.id()), H5Fclose,
              "cannot create file", path);
  return File(std::move(file), path);
}

File File::open_read_only(const std::string& path) {
  silence_errors();
  // Checked up front for messages that say what is wrong in plain words; HDF5's
  // own ("unable to open file: file signature not found") follows otherwise.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw std::runtime_error("HDF5: cannot open file '" + path + "': no such file");
  }
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 == 0) {
    throw std::runtime_error("HDF5: cannot open file '" + path + "': not an HDF5 file");
  }
  if (is_hdf5 < 0) fail("cannot open file", path);
  const Handle fapl = file_access(path);
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.id()), H5Fclose, "cannot open file", path);
  return File(std::move(file), path);
}

void File::close() {
  root_.close();
  file_.close();
}

}  // namespace tube::h5
