// An independent checker of an XDMF 3 file over HDF5 data (result.xdmf over
// result.h5): a small strict XML reader, then every DataItem against the dataset
// it names. It uses the HDF5 C API directly and none of the engine's XDMF or
// result-file code, so a writer bug is not mirrored by the reader.
//
// Checked: well-formed XML (one root, matching tags, quoted unique attributes,
// the five predefined entities and character references only, no DOCTYPE);
// Xdmf Version 3.0 > Domain > temporal collections of Uniform grids, each with
// one Time, one Topology, one Geometry and Node-centred Attributes; every
// DataItem is Format="HDF", names a file by a relative name next to the XDMF
// file and a dataset in it whose shape and number type are the declared ones;
// Triangle/Polyvertex connectivity indices lie in 0..points-1; the times
// increase, and equal the `time` attribute of the group the grid's geometry comes
// from.
#pragma once

#include <hdf5.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace tube::xdmf_check {

// ---------------------------------------------------------------- XML

struct Element {
  std::string name;
  std::vector<std::pair<std::string, std::string>> attributes;  // in document order
  std::vector<std::unique_ptr<Element>> children;
  std::string text;  // character data directly inside, entities resolved

  const std::string* attribute(const std::string& n) const {
    for (const auto& [k, v] : attributes)
      if (k == n) return &v;
    return nullptr;
  }
  std::vector<const Element*> all(const std::string& n) const {
    std::vector<const Element*> out;
    for (const auto& c : children)
      if (c->name == n) out.push_back(c.get());
    return out;
  }
};

class XmlParser {
 public:
  explicit XmlParser(std::string text) : s_(std::move(text)) {}

  std::unique_ptr<Element> parse() {
    if (s_.compare(0, 3, "\xEF\xBB\xBF") == 0) i_ = 3;  // a UTF-8 byte order mark
    if (s_.compare(i_, 5, "<?xml") == 0) {
      const std::size_t end = s_.find("?>", i_);
      if (end == std::string::npos) fail("unterminated XML declaration");
      i_ = end + 2;
    }
    misc();
    if (i_ >= s_.size() || s_[i_] != '<') fail("no root element");
    std::unique_ptr<Element> root = element();
    misc();
    if (i_ != s_.size()) fail("content after the root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    std::size_t line = 1;
    for (std::size_t k = 0; k < i_ && k < s_.size(); ++k) line += s_[k] == '\n';
    throw std::runtime_error("XML line " + std::to_string(line) + ": " + why);
  }
  static bool space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  static bool name_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == ':' || c == '-' || c == '.';
  }
  void skip_space() {
    while (i_ < s_.size() && space(s_[i_])) ++i_;
  }
  // Whitespace, comments and processing instructions between elements.
  void misc() {
    for (;;) {
      skip_space();
      if (s_.compare(i_, 4, "<!--") == 0) {
        const std::size_t end = s_.find("-->", i_ + 4);
        if (end == std::string::npos) fail("unterminated comment");
        i_ = end + 3;
      } else if (s_.compare(i_, 9, "<!DOCTYPE") == 0) {
        fail("DOCTYPE (and with it entity definitions) is not accepted");
      } else if (s_.compare(i_, 2, "<?") == 0) {
        const std::size_t end = s_.find("?>", i_);
        if (end == std::string::npos) fail("unterminated processing instruction");
        i_ = end + 2;
      } else {
        return;
      }
    }
  }
  std::string name() {
    const std::size_t start = i_;
    while (i_ < s_.size() && name_char(s_[i_])) ++i_;
    if (i_ == start || std::isdigit(static_cast<unsigned char>(s_[start]))) fail("expected a name");
    return s_.substr(start, i_ - start);
  }
  std::string decode(const std::string& raw) const {
    std::string out;
    for (std::size_t k = 0; k < raw.size(); ++k) {
      if (raw[k] == '<') fail("'<' in text or attribute value");
      if (raw[k] != '&') {
        out += raw[k];
        continue;
      }
      const std::size_t end = raw.find(';', k);
      if (end == std::string::npos) fail("unterminated entity reference");
      const std::string ent = raw.substr(k + 1, end - k - 1);
      if (ent == "amp") out += '&';
      else if (ent == "lt") out += '<';
      else if (ent == "gt") out += '>';
      else if (ent == "quot") out += '"';
      else if (ent == "apos") out += '\'';
      else if (ent.size() > 1 && ent[0] == '#') {
        const bool hex = ent[1] == 'x';
        char* stop = nullptr;
        const long code = std::strtol(ent.c_str() + (hex ? 2 : 1), &stop, hex ? 16 : 10);
        if (*stop != '\0' || code <= 0 || code > 127) fail("character reference '&" + ent + ";' (ASCII only here)");
        out += static_cast<char>(code);
      } else {
        fail("unknown entity '&" + ent + ";'");
      }
      k = end;
    }
    return out;
  }
  std::unique_ptr<Element> element() {
    ++i_;  // '<'
    auto e = std::make_unique<Element>();
    e->name = name();
    std::set<std::string> seen;
    for (;;) {
      const bool had_space = i_ < s_.size() && space(s_[i_]);
      skip_space();
      if (i_ >= s_.size()) fail("unterminated start tag <" + e->name);
      if (s_.compare(i_, 2, "/>") == 0) {
        i_ += 2;
        return e;
      }
      if (s_[i_] == '>') {
        ++i_;
        break;
      }
      if (!had_space) fail("attributes of <" + e->name + "> must be separated by whitespace");
      const std::string key = name();
      skip_space();
      if (i_ >= s_.size() || s_[i_] != '=') fail("attribute '" + key + "' without '='");
      ++i_;
      skip_space();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) fail("attribute '" + key + "' not quoted");
      const char quote = s_[i_++];
      const std::size_t end = s_.find(quote, i_);
      if (end == std::string::npos) fail("unterminated value of attribute '" + key + "'");
      if (!seen.insert(key).second) fail("attribute '" + key + "' given twice in <" + e->name + ">");
      e->attributes.emplace_back(key, decode(s_.substr(i_, end - i_)));
      i_ = end + 1;
    }
    // Content: text, child elements, comments, until the matching end tag.
    for (;;) {
      const std::size_t lt = s_.find('<', i_);
      if (lt == std::string::npos) fail("<" + e->name + "> is never closed");
      e->text += decode(s_.substr(i_, lt - i_));
      i_ = lt;
      if (s_.compare(i_, 4, "<!--") == 0) {
        const std::size_t end = s_.find("-->", i_ + 4);
        if (end == std::string::npos) fail("unterminated comment");
        i_ = end + 3;
      } else if (s_.compare(i_, 2, "</") == 0) {
        i_ += 2;
        const std::string closing = name();
        skip_space();
        if (closing != e->name) fail("</" + closing + "> closes <" + e->name + ">");
        if (i_ >= s_.size() || s_[i_] != '>') fail("malformed end tag </" + closing);
        ++i_;
        return e;
      } else if (s_.compare(i_, 2, "<!") == 0 || s_.compare(i_, 2, "<?") == 0) {
        fail("CDATA, declarations and processing instructions are not expected inside elements");
      } else {
        e->children.push_back(element());
      }
    }
  }

  std::string s_;
  std::size_t i_ = 0;
};

// ---------------------------------------------------------------- HDF5 (C API)

struct H5Id {
  hid_t id = H5I_INVALID_HID;
  herr_t (*close)(hid_t) = nullptr;
  H5Id(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  H5Id(const H5Id&) = delete;
  H5Id& operator=(const H5Id&) = delete;
  ~H5Id() {
    if (id >= 0) close(id);
  }
};

// ---------------------------------------------------------------- the check

struct Grid {
  double time = 0;
  std::string group;            // "/snapshots/000003" or "/final"
  std::string topology;         // "Triangle", "Polyvertex"
  std::size_t points = 0, cells = 0;
  std::map<std::string, std::string> attributes;  // name -> dataset path
  std::string geometry;         // dataset path
};

struct Collection {
  std::string name;
  std::vector<Grid> grids;
};

struct Report {
  std::vector<std::string> problems;  // empty: the file passed
  std::vector<Collection> collections;
  std::string describe() const {
    std::string s;
    for (const std::string& p : problems) s += "  " + p + "\n";
    return s;
  }
};

class Checker {
 public:
  explicit Checker(std::filesystem::path xdmf) : xdmf_(std::move(xdmf)) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~Checker() {
    for (auto& [name, id] : files_) H5Fclose(id);
  }

  Report run() {
    std::ifstream in(xdmf_, std::ios::binary);
    if (!in) {
      report_.problems.push_back("cannot open " + xdmf_.string());
      return report_;
    }
    std::ostringstream os;
    os << in.rdbuf();
    return run_text(os.str());
  }

  Report run_text(const std::string& text) {
    std::unique_ptr<Element> root;
    try {
      root = XmlParser(text).parse();
    } catch (const std::exception& e) {
      report_.problems.push_back(e.what());
      return report_;
    }
    if (root->name != "Xdmf") problem("root element is <" + root->name + ">, not <Xdmf>");
    if (!root->attribute("Version") || *root->attribute("Version") != "3.0") problem("<Xdmf> has no Version=\"3.0\"");
    const auto domains = root->all("Domain");
    if (domains.size() != 1 || root->children.size() != 1) {
      problem("<Xdmf> must hold exactly one <Domain>");
      return report_;
    }
    for (const auto& c : domains[0]->children) {
      if (c->name != "Grid") {
        problem("<Domain> holds a <" + c->name + ">");
        continue;
      }
      collection(*c);
    }
    if (report_.collections.empty()) problem("no temporal collection");
    return report_;
  }

 private:
  void problem(const std::string& p) { report_.problems.push_back(p); }

  static std::string attr(const Element& e, const std::string& n) {
    const std::string* v = e.attribute(n);
    return v ? *v : std::string();
  }

  void collection(const Element& g) {
    Collection col;
    col.name = attr(g, "Name");
    if (attr(g, "GridType") != "Collection" || attr(g, "CollectionType") != "Temporal") {
      problem("grid '" + col.name + "' is not GridType=\"Collection\" CollectionType=\"Temporal\"");
    }
    for (const auto& c : g.children) {
      if (c->name != "Grid") {
        problem("collection '" + col.name + "' holds a <" + c->name + ">");
        continue;
      }
      col.grids.push_back(uniform(*c, col.name));
    }
    if (col.grids.empty()) problem("collection '" + col.name + "' has no grids");
    for (std::size_t k = 1; k < col.grids.size(); ++k) {
      if (!(col.grids[k].time > col.grids[k - 1].time)) {
        problem("collection '" + col.name + "': time " + std::to_string(col.grids[k].time) +
                " does not increase");
      }
    }
    report_.collections.push_back(std::move(col));
  }

  const Element* one(const Element& g, const std::string& n, const std::string& where) {
    const auto v = g.all(n);
    if (v.size() != 1) {
      problem(where + ": " + std::to_string(v.size()) + " <" + n + "> elements, expected 1");
      return nullptr;
    }
    return v[0];
  }

  Grid uniform(const Element& g, const std::string& col) {
    Grid out;
    const std::string where = col + "/" + attr(g, "Name");
    if (attr(g, "GridType") != "Uniform") problem(where + ": not GridType=\"Uniform\"");
    for (const auto& c : g.children) {
      if (c->name != "Time" && c->name != "Topology" && c->name != "Geometry" && c->name != "Attribute") {
        problem(where + ": unexpected <" + c->name + ">");
      }
    }
    const Element* time = one(g, "Time", where);
    const Element* topo = one(g, "Topology", where);
    const Element* geom = one(g, "Geometry", where);
    if (time) {
      if (!time->children.empty()) problem(where + ": <Time> with children");
      if (!number(attr(*time, "Value"), &out.time)) problem(where + ": <Time Value> is not a number");
    }
    // Geometry first: its point count bounds the connectivity.
    std::optional<Data> points;
    if (geom) {
      if (attr(*geom, "GeometryType") != "XYZ") problem(where + ": GeometryType is not XYZ");
      points = data(*geom, where + "/Geometry");
      if (points) {
        if (points->dims.size() != 2 || points->dims[1] != 3) problem(where + ": geometry is not P x 3");
        else out.points = points->dims[0];
        out.geometry = points->path;
        const std::size_t slash = points->path.rfind('/');
        out.group = points->path.substr(0, slash);
        group_time(*points, out.time, where);
      }
    }
    if (topo) topology(*topo, out, where);
    for (const Element* a : g.all("Attribute")) {
      const std::string name = attr(*a, "Name");
      if (name.empty() || out.attributes.count(name)) problem(where + ": attribute without a unique Name");
      if (attr(*a, "Center") != "Node") problem(where + "/" + name + ": Center is not Node");
      const std::string type = attr(*a, "AttributeType");
      const std::optional<Data> d = data(*a, where + "/" + name);
      if (!d) continue;
      out.attributes[name] = d->path;
      const bool scalar = (d->dims.size() == 1 || (d->dims.size() == 2 && d->dims[1] == 1));
      const bool vector = d->dims.size() == 2 && d->dims[1] == 3;
      if (d->dims.empty() || d->dims[0] != out.points) {
        problem(where + "/" + name + ": " + std::to_string(d->dims.empty() ? 0 : d->dims[0]) +
                " rows for " + std::to_string(out.points) + " points");
      }
      if (type == "Scalar" ? !scalar : type == "Vector" ? !vector : true) {
        problem(where + "/" + name + ": AttributeType '" + type + "' does not fit its shape");
      }
    }
    return out;
  }

  void topology(const Element& t, Grid& out, const std::string& where) {
    out.topology = attr(t, "TopologyType");
    std::size_t per = 0;
    if (out.topology == "Triangle") per = 3;
    else if (out.topology == "Polyvertex") {
      per = 1;
      if (attr(t, "NodesPerElement") != "1") problem(where + ": Polyvertex without NodesPerElement=\"1\"");
    } else {
      problem(where + ": TopologyType '" + out.topology + "' is not Triangle or Polyvertex");
      return;
    }
    const std::optional<Data> d = data(t, where + "/Topology");
    if (!d) return;
    const bool shape_ok = per == 1 ? (d->dims.size() == 1 || (d->dims.size() == 2 && d->dims[1] == 1))
                                   : (d->dims.size() == 2 && d->dims[1] == per);
    if (!shape_ok) problem(where + ": connectivity is not cells x " + std::to_string(per));
    out.cells = d->dims.empty() ? 0 : d->dims[0];
    if (attr(t, "NumberOfElements") != std::to_string(out.cells)) {
      problem(where + ": NumberOfElements " + attr(t, "NumberOfElements") + " for " +
              std::to_string(out.cells) + " cells");
    }
    if (d->cls != H5T_INTEGER) {
      problem(where + ": connectivity is not integer");
      return;
    }
    // Every index in 0..points-1 (read as int64; checked once per dataset).
    if (!checked_connectivity_.insert(d->path + "<" + std::to_string(out.points)).second) return;
    std::vector<long long> v(d->count);
    const H5Id ds(H5Dopen2(d->file, d->path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!v.empty() && H5Dread(ds.id, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0) {
      problem(where + ": cannot read " + d->path);
      return;
    }
    for (const long long i : v) {
      if (i < 0 || static_cast<std::size_t>(i) >= out.points) {
        problem(where + ": connectivity index " + std::to_string(i) + " outside 0.." +
                std::to_string(out.points) + " - 1");
        return;
      }
    }
  }

  struct Data {
    hid_t file = H5I_INVALID_HID;
    std::string path;
    std::vector<hsize_t> dims;
    H5T_class_t cls = H5T_NO_CLASS;
    std::size_t count = 1;
  };

  static bool number(const std::string& s, double* out) {
    if (s.empty()) return false;
    char* end = nullptr;
    errno = 0;
    *out = std::strtod(s.c_str(), &end);
    return *end == '\0' && errno == 0;
  }

  // The one DataItem of `e`, checked against the dataset it names.
  std::optional<Data> data(const Element& e, const std::string& where) {
    const auto items = e.all("DataItem");
    if (items.size() != 1) {
      problem(where + ": " + std::to_string(items.size()) + " DataItems, expected 1");
      return std::nullopt;
    }
    const Element& d = *items[0];
    if (attr(d, "Format") != "HDF") problem(where + ": DataItem Format is not HDF");
    // "file.h5:/path", the file by a relative name.
    std::string ref = d.text;
    const auto trim = [](std::string& s) {
      while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
      std::size_t k = 0;
      while (k < s.size() && std::isspace(static_cast<unsigned char>(s[k]))) ++k;
      s.erase(0, k);
    };
    trim(ref);
    const std::size_t colon = ref.find(":/");
    if (colon == std::string::npos || colon == 0) {
      problem(where + ": DataItem '" + ref + "' is not file:/path");
      return std::nullopt;
    }
    const std::string name = ref.substr(0, colon);
    Data out;
    out.path = ref.substr(colon + 1);
    if (std::filesystem::path(name).is_absolute() || name.find('/') != std::string::npos) {
      problem(where + ": HDF5 file '" + name + "' is not a bare relative file name");
    }
    out.file = open_file(name, where);
    if (out.file < 0) return std::nullopt;
    if (H5Lexists(out.file, out.path.c_str(), H5P_DEFAULT) <= 0) {
      problem(where + ": no dataset " + name + ":" + out.path);
      return std::nullopt;
    }
    const H5Id ds(H5Dopen2(out.file, out.path.c_str(), H5P_DEFAULT), H5Dclose);
    if (ds.id < 0) {
      problem(where + ": " + out.path + " is not a dataset");
      return std::nullopt;
    }
    const H5Id space(H5Dget_space(ds.id), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space.id);
    out.dims.resize(static_cast<std::size_t>(std::max(rank, 0)));
    if (rank > 0) H5Sget_simple_extent_dims(space.id, out.dims.data(), nullptr);
    for (const hsize_t k : out.dims) out.count *= k;
    // Declared shape.
    std::istringstream dims_text(attr(d, "Dimensions"));
    std::vector<hsize_t> declared;
    for (unsigned long long k; dims_text >> k;) declared.push_back(k);
    if (!dims_text.eof() || declared != out.dims) {
      std::string actual;
      for (const hsize_t k : out.dims) actual += std::to_string(k) + " ";
      problem(where + ": Dimensions '" + attr(d, "Dimensions") + "' but " + out.path + " is " + actual);
    }
    // Declared number type.
    const H5Id type(H5Dget_type(ds.id), H5Tclose);
    out.cls = H5Tget_class(type.id);
    const std::size_t size = H5Tget_size(type.id);
    const bool is_signed = out.cls == H5T_INTEGER && H5Tget_sign(type.id) == H5T_SGN_2;
    const std::string nt = attr(d, "NumberType"), precision = attr(d, "Precision");
    std::string want;
    if (out.cls == H5T_FLOAT) want = "Float";
    else if (out.cls == H5T_INTEGER) want = std::string(is_signed ? "" : "U") + (size == 1 ? "Char" : "Int");
    if (nt != want || precision != std::to_string(size)) {
      problem(where + ": declared " + nt + "/" + precision + " but " + out.path + " holds " + want + "/" +
              std::to_string(size));
    }
    return out;
  }

  hid_t open_file(const std::string& name, const std::string& where) {
    const auto it = files_.find(name);
    if (it != files_.end()) return it->second;
    const std::filesystem::path p = xdmf_.parent_path() / name;
    // The close degree of the engine's own readers: HDF5 refuses a second open of
    // a file with another one, and a test may still hold a ResultReader on it.
    const H5Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_fclose_degree(fapl.id, H5F_CLOSE_STRONG);
    const hid_t f = std::filesystem::exists(p) ? H5Fopen(p.c_str(), H5F_ACC_RDONLY, fapl.id) : -1;
    if (f < 0) problem(where + ": cannot open HDF5 file '" + p.string() + "' (next to the XDMF file)");
    else files_[name] = f;
    return f;
  }

  // The time of a grid is its group's `time` attribute, exactly.
  void group_time(const Data& d, double t, const std::string& where) {
    const std::string group = d.path.substr(0, d.path.rfind('/'));
    if (group.empty()) return;
    const htri_t has = H5Aexists_by_name(d.file, group.c_str(), "time", H5P_DEFAULT);
    if (has <= 0) {
      problem(where + ": group " + group + " has no time attribute");
      return;
    }
    const H5Id a(H5Aopen_by_name(d.file, group.c_str(), "time", H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    double value = 0;
    if (a.id < 0 || H5Aread(a.id, H5T_NATIVE_DOUBLE, &value) < 0) {
      problem(where + ": cannot read " + group + "@time");
    } else if (value != t) {
      problem(where + ": Time " + std::to_string(t) + " but " + group + "@time = " + std::to_string(value));
    }
  }

  std::filesystem::path xdmf_;
  std::map<std::string, hid_t> files_;
  std::set<std::string> checked_connectivity_;
  Report report_;
};

inline Report check_file(const std::filesystem::path& xdmf) { return Checker(xdmf).run(); }
// `text` as if it were the file at `xdmf` (its folder is where the HDF5 files are).
inline Report check_text(const std::filesystem::path& xdmf, const std::string& text) {
  return Checker(xdmf).run_text(text);
}

}  // namespace tube::xdmf_check
