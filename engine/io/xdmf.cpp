#include "io/xdmf.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/hdf5.hpp"
#include "io/result_file.hpp"

namespace tube {

namespace {

// The few characters XML gives a meaning to, in attribute values and text.
std::string xml_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&apos;"; break;
      default: out += c;
    }
  }
  return out;
}

// Shortest text that reads back as the same double (%.17g always does).
std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// XDMF's name of an HDF5 element type.
std::string number_type(const h5::ElementType& t, const std::string& where) {
  if (t.cls == H5T_FLOAT && (t.size == 4 || t.size == 8)) return "NumberType=\"Float\" Precision=\"" + std::to_string(t.size) + "\"";
  if (t.cls == H5T_INTEGER && (t.size == 1 || t.size == 2 || t.size == 4 || t.size == 8)) {
    // XDMF spells 8-bit integers Char/UChar and the wider ones Int/UInt.
    const std::string base = t.size == 1 ? "Char" : "Int";
    return "NumberType=\"" + std::string(t.is_signed ? "" : "U") + base + "\" Precision=\"" + std::to_string(t.size) + "\"";
  }
  throw std::runtime_error("XDMF: dataset '" + where + "' has an element type XDMF cannot describe");
}

// What a DataItem refers to: a dataset, its path in the file, its shape and type.
struct Item {
  std::string path;  // "/snapshots/000000/mesh_points"
  std::vector<hsize_t> dims;
  std::string type;  // NumberType="..." Precision="..."
};

std::optional<Item> item(const h5::Group& g, const std::string& group_path, const std::string& name) {
  if (!g.contains(name)) return std::nullopt;
  const h5::Dataset ds = g.open_dataset(name);
  Item it{group_path + "/" + name, ds.dims(), ""};
  it.type = number_type(ds.element_type(), ds.path());
  return it;
}

Item required(const h5::Group& g, const std::string& group_path, const std::string& name) {
  std::optional<Item> it = item(g, group_path, name);
  if (!it) throw std::runtime_error("XDMF: result file has no '" + group_path + "/" + name + "'");
  return *it;
}

class Text {
 public:
  explicit Text(std::string heavy) : heavy_(xml_escape(heavy)) {}
  std::string& str() { return s_; }
  void line(int depth, const std::string& text) {
    s_.append(static_cast<std::size_t>(2 * depth), ' ');
    s_ += text;
    s_ += '\n';
  }
  void data_item(int depth, const Item& it) {
    std::string dims;
    for (const hsize_t d : it.dims) {
      if (!dims.empty()) dims += ' ';
      dims += std::to_string(d);
    }
    line(depth, "<DataItem Dimensions=\"" + dims + "\" " + it.type + " Format=\"HDF\">" + heavy_ + ":" +
                    xml_escape(it.path) + "</DataItem>");
  }
  // An attribute of a grid; `rows` is the count it must have (points or bodies).
  void attribute(int depth, const std::string& name, const std::optional<Item>& it, hsize_t rows,
                 const std::string& where) {
    if (!it) return;
    const bool vector = it->dims.size() == 2 && it->dims[1] == 3;
    if (it->dims.empty() || it->dims[0] != rows || (it->dims.size() != 1 && !vector)) {
      throw std::runtime_error("XDMF: '" + it->path + "' does not have one row of 1 or 3 values per " + where);
    }
    line(depth, "<Attribute Name=\"" + name + "\" AttributeType=\"" + (vector ? "Vector" : "Scalar") +
                    "\" Center=\"Node\">");
    data_item(depth + 1, *it);
    line(depth, "</Attribute>");
  }

 private:
  std::string heavy_;
  std::string s_;
};

struct Step {
  std::string name;  // "000000" or "final"
  std::string path;  // "/snapshots/000000" or "/final"
  double time;       // s
};

}  // namespace

std::string result_xdmf(const std::string& h5_path, const std::string& heavy_name) {
  if (heavy_name.empty() || heavy_name.find('/') != std::string::npos) {
    throw std::invalid_argument("XDMF: the HDF5 file must be named by a bare file name, not '" + heavy_name + "'");
  }
  const h5::File file = h5::File::open_read_only(h5_path);
  const h5::Group& root = file.root();
  if (!root.has_attribute("format") || root.string_attribute("format") != kResultFormat) {
    throw std::runtime_error("XDMF: '" + h5_path + "' is not a " + kResultFormat + " file");
  }
  if (!root.contains("bodies") || !root.open_group("bodies").contains("index")) {
    throw std::runtime_error("XDMF: '" + h5_path +
                             "' has no /bodies/index (it was written by an engine older than result.xdmf)");
  }
  const h5::Group bodies = root.open_group("bodies");
  const Item body_index = required(bodies, "/bodies", "index");
  const std::optional<Item> mass = item(bodies, "/bodies", "mass");
  const std::optional<Item> volume = item(bodies, "/bodies", "volume");
  const hsize_t n = body_index.dims.at(0);
  // The surface series needs /mesh (the spec's output.mesh).
  const bool surface = root.contains("mesh");
  std::optional<Item> triangles, point_body, point_cluster;
  hsize_t points = 0;
  if (surface) {
    const h5::Group mesh = root.open_group("mesh");
    triangles = required(mesh, "/mesh", "triangles");
    point_body = required(mesh, "/mesh", "point_body");
    point_cluster = item(mesh, "/mesh", "point_cluster");
    points = point_body->dims.at(0);
    if (triangles->dims.size() != 2 || triangles->dims[1] != 3) {
      throw std::runtime_error("XDMF: '/mesh/triangles' of '" + h5_path + "' is not T x 3");
    }
  }

  // Time steps: the snapshots in index order, then /final when later.
  std::vector<Step> steps;
  if (root.contains("snapshots")) {
    const h5::Group snaps = root.open_group("snapshots");
    std::vector<std::string> names = snaps.members();
    std::sort(names.begin(), names.end());  // six digits: name order is index order
    for (const std::string& name : names) {
      steps.push_back({name, "/snapshots/" + name, snaps.open_group(name).double_attribute("time")});
    }
  }
  if (root.contains("final")) {
    const double t = root.open_group("final").double_attribute("time");
    if (steps.empty() || t > steps.back().time) steps.push_back({"final", "/final", t});
  }
  if (steps.empty()) throw std::runtime_error("XDMF: '" + h5_path + "' has neither snapshots nor /final");
  for (std::size_t k = 1; k < steps.size(); ++k) {
    if (!(steps[k].time > steps[k - 1].time)) {
      throw std::runtime_error("XDMF: '" + h5_path + "': time of " + steps[k].path + " (" +
                               number_text(steps[k].time) + " s) does not follow " + steps[k - 1].path);
    }
  }

  Text x(heavy_name);
  x.str().reserve(steps.size() * 4000 + 1000);
  x.line(0, "<?xml version=\"1.0\" encoding=\"utf-8\"?>");
  x.line(0, "<Xdmf Version=\"3.0\">");
  x.line(1, "<Domain>");
  // One step's uniform grid, up to its geometry: the step's group, whose
  // `positions` dataset (rows x 3) places the grid's points; the topology's
  // connectivity is `cells` (its opening tag given). The caller adds the
  // attributes and closes the grid.
  auto step_grid = [&](const Step& s, const std::string& grid, const char* positions, hsize_t rows,
                       const char* row_name, const std::string& topology, const Item& cells) {
    h5::Group g = root.open_group(s.path.substr(1));
    const Item pos = required(g, s.path, positions);
    if (pos.dims.size() != 2 || pos.dims[0] != rows || pos.dims[1] != 3) {
      throw std::runtime_error("XDMF: '" + pos.path + "' of '" + h5_path + "' is not " + row_name +
                               " x 3 with " + row_name + " = " + std::to_string(rows));
    }
    x.line(3, "<Grid Name=\"" + grid + "_" + s.name + "\" GridType=\"Uniform\">");
    x.line(4, "<Time Value=\"" + number_text(s.time) + "\"/>");
    x.line(4, topology);
    x.data_item(5, cells);
    x.line(4, "</Topology>");
    x.line(4, "<Geometry GeometryType=\"XYZ\">");
    x.data_item(5, pos);
    x.line(4, "</Geometry>");
    return g;
  };
  // Grid 1: the bodies' surfaces.
  if (surface) {
    x.line(2, "<Grid Name=\"surface\" GridType=\"Collection\" CollectionType=\"Temporal\">");
    for (const Step& s : steps) {
      const h5::Group g = step_grid(s, "surface", "mesh_points", points, "P",
                                    "<Topology TopologyType=\"Triangle\" NumberOfElements=\"" +
                                        std::to_string(triangles->dims[0]) + "\">",
                                    *triangles);
      x.attribute(4, "body", point_body, points, "mesh point");
      x.attribute(4, "cluster", point_cluster, points, "mesh point");
      x.attribute(4, "fragment", item(g, s.path, "mesh_fragment"), points, "mesh point");
      x.attribute(4, "broken", item(g, s.path, "mesh_broken"), points, "mesh point");
      x.attribute(4, "velocity", item(g, s.path, "mesh_velocity"), points, "mesh point");
      x.line(3, "</Grid>");
    }
    x.line(2, "</Grid>");
  }
  // Grid 2: the bodies' centres of mass.
  x.line(2, "<Grid Name=\"centres\" GridType=\"Collection\" CollectionType=\"Temporal\">");
  for (const Step& s : steps) {
    const h5::Group g = step_grid(s, "centres", "position", n, "N",
                                  "<Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" +
                                      std::to_string(n) + "\" NodesPerElement=\"1\">",
                                  body_index);
    x.attribute(4, "cluster", item(g, s.path, "cluster"), n, "body");
    x.attribute(4, "fragment", item(g, s.path, "fragment"), n, "body");
    x.attribute(4, "broken", item(g, s.path, "broken"), n, "body");
    x.attribute(4, "velocity", item(g, s.path, "velocity"), n, "body");
    x.attribute(4, "angular_velocity", item(g, s.path, "angular_velocity"), n, "body");
    x.attribute(4, "mass", mass, n, "body");
    x.attribute(4, "volume", volume, n, "body");
    x.line(3, "</Grid>");
  }
  x.line(2, "</Grid>");
  // Grid 3: the walls (plates, mould) as drawn at each state (/walls; files
  // before it have none, and a resumed run's earlier snapshots may lack them).
  if (root.contains("walls")) {
    const h5::Group walls = root.open_group("walls");
    const Item wall_triangles = required(walls, "/walls", "triangles");
    const Item point_wall = required(walls, "/walls", "point_wall");
    const hsize_t q = point_wall.dims.at(0);
    if (wall_triangles.dims.size() != 2 || wall_triangles.dims[1] != 3) {
      throw std::runtime_error("XDMF: '/walls/triangles' of '" + h5_path + "' is not U x 3");
    }
    std::vector<Step> wall_steps;
    for (const Step& s : steps)
      if (root.open_group(s.path.substr(1)).contains("wall_mesh_points")) wall_steps.push_back(s);
    if (!wall_steps.empty() && q > 0) {
      x.line(2, "<Grid Name=\"walls\" GridType=\"Collection\" CollectionType=\"Temporal\">");
      for (const Step& s : wall_steps) {
        step_grid(s, "walls", "wall_mesh_points", q, "Q",
                  "<Topology TopologyType=\"Triangle\" NumberOfElements=\"" +
                      std::to_string(wall_triangles.dims[0]) + "\">",
                  wall_triangles);
        x.attribute(4, "wall", point_wall, q, "wall mesh point");
        x.line(3, "</Grid>");
      }
      x.line(2, "</Grid>");
    }
  }
  x.line(1, "</Domain>");
  x.line(0, "</Xdmf>");
  return std::move(x.str());
}

void write_result_xdmf(const std::string& h5_path, const std::string& xdmf_path) {
  const std::string heavy = std::filesystem::path(h5_path).filename().string();
  write_file_atomically(xdmf_path, result_xdmf(h5_path, heavy), "XDMF");
}

}  // namespace tube
