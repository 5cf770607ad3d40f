// ResultReader (result_file.hpp): result.h5 read back with every shape and row
// count checked, so that a wrong file is an error, not undefined behaviour.
#include <algorithm>
#include <stdexcept>

#include "io/hdf5.hpp"
#include "io/result_file.hpp"
#include "io/result_names.hpp"

namespace tube {

namespace {

using result_detail::kReservedRootAttributes;
using result_detail::snapshot_name;

[[noreturn]] void bad_layout(const std::string& where, const std::string& why) {
  throw std::runtime_error("result file: '" + where + "': " + why);
}

template <class T>
std::vector<T> read_column(const h5::Group& g, const std::string& name,
                           std::optional<std::size_t> rows = std::nullopt) {
  std::vector<T> v = g.open_dataset(name).read<T>(nullptr, 1);
  if (rows && v.size() != *rows) {
    bad_layout(g.child_path(name),
               std::to_string(v.size()) + " rows, expected " + std::to_string(*rows));
  }
  return v;
}

std::vector<double> read_matrix(const h5::Group& g, const std::string& name, std::size_t cols,
                                std::optional<std::size_t> rows) {
  std::vector<hsize_t> dims;
  std::vector<double> flat = g.open_dataset(name).read<double>(&dims, 2);
  if (dims[1] != cols || (rows && dims[0] != *rows)) {
    bad_layout(g.child_path(name), "shape " + std::to_string(dims[0]) + " x " +
                                       std::to_string(dims[1]) + ", expected " +
                                       (rows ? std::to_string(*rows) : std::string("N")) + " x " +
                                       std::to_string(cols));
  }
  return flat;
}

std::vector<Vec3> read_vec3(const h5::Group& g, const std::string& name,
                            std::optional<std::size_t> rows = std::nullopt) {
  const std::vector<double> flat = read_matrix(g, name, 3, rows);
  std::vector<Vec3> out(flat.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = Vec3(flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]);
  }
  return out;
}

std::vector<Quat> read_quat(const h5::Group& g, const std::string& name, std::size_t rows) {
  const std::vector<double> flat = read_matrix(g, name, 4, rows);
  std::vector<Quat> out(rows);
  for (std::size_t i = 0; i < rows; ++i) {
    // Eigen's (w, x, y, z) constructor; stored values are not renormalised.
    out[i] = Quat(flat[4 * i], flat[4 * i + 1], flat[4 * i + 2], flat[4 * i + 3]);
  }
  return out;
}

Snapshot read_state(const h5::Group& g) {
  Snapshot s;
  s.time = g.double_attribute("time");
  s.step = g.int_attribute("step");
  s.position = read_vec3(g, "position");
  const std::size_t n = s.position.size();
  s.orientation = read_quat(g, "orientation", n);
  s.velocity = read_vec3(g, "velocity", n);
  s.angular_velocity = read_vec3(g, "angular_velocity", n);
  s.cluster = read_column<std::int64_t>(g, "cluster", n);
  if (g.contains("bond_state")) s.bond_state = read_column<std::int8_t>(g, "bond_state");
  if (g.contains("fragment")) s.fragment = read_column<std::int64_t>(g, "fragment", n);
  if (g.contains("broken")) s.broken = read_column<std::int8_t>(g, "broken", n);
  if (g.contains("mesh_points")) {
    Snapshot::Mesh m;
    std::vector<hsize_t> dims;
    m.points = g.open_dataset("mesh_points").read<float>(&dims, 2);
    if (dims[1] != 3) bad_layout(g.child_path("mesh_points"), "not P x 3");
    const std::size_t p = dims[0];
    const std::vector<double> v = read_matrix(g, "mesh_velocity", 3, p);
    m.velocity.assign(v.begin(), v.end());
    m.fragment = read_column<std::int32_t>(g, "mesh_fragment", p);
    m.broken = read_column<std::int8_t>(g, "mesh_broken", p);
    s.mesh = std::move(m);
  }
  if (g.contains("wall_position")) {
    Snapshot::Walls w;
    w.position = read_vec3(g, "wall_position");
    const std::size_t nw = w.position.size();
    w.velocity = read_vec3(g, "wall_velocity", nw);
    w.force = read_vec3(g, "wall_force", nw);
    std::vector<hsize_t> dims;
    w.mesh_points = g.open_dataset("wall_mesh_points").read<float>(&dims, 2);
    if (dims[1] != 3) bad_layout(g.child_path("wall_mesh_points"), "not Q x 3");
    s.walls = std::move(w);
  }
  return s;
}

nlohmann::json parse_json_attribute(const h5::Object& o, const std::string& name) {
  const std::string text = o.string_attribute(name);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    bad_layout(o.path(), "attribute '" + name + "' is not valid JSON: " + e.what());
  }
}

}  // namespace

ResultReader::ResultReader(const std::string& path)
    : file_(std::make_unique<h5::File>(h5::File::open_read_only(path))) {
  const h5::Group& root = file_->root();
  if (!root.has_attribute("format") || root.string_attribute("format") != kResultFormat) {
    throw std::runtime_error("result file: '" + path + "' is not a " + kResultFormat +
                             " file (root attribute 'format' missing or different)");
  }
  const std::int64_t version = format_version();
  if (version < 1 || version > kResultFormatVersion) {
    throw std::runtime_error("result file: '" + path + "' has format_version " +
                             std::to_string(version) + "; this reader knows 1.." +
                             std::to_string(kResultFormatVersion));
  }
}

ResultReader::ResultReader(ResultReader&&) noexcept = default;
ResultReader& ResultReader::operator=(ResultReader&&) noexcept = default;
ResultReader::~ResultReader() = default;

const std::string& ResultReader::path() const { return file_->path(); }

std::int64_t ResultReader::format_version() const {
  return file_->root().int_attribute("format_version");
}

RootInfo ResultReader::root() const {
  const h5::Group& root = file_->root();
  RootInfo info;
  info.run_id = root.string_attribute("run_id");
  info.kind = root.string_attribute("kind");
  info.engine_version = root.string_attribute("engine_version");
  info.spec = parse_json_attribute(root, "spec");
  // Non-string attributes someone added with another tool are not ours to interpret.
  for (const std::string& name : root.attribute_names()) {
    if (kReservedRootAttributes.count(name) == 0 && root.attribute_class(name) == H5T_STRING) {
      info.extra[name] = root.string_attribute(name);
    }
  }
  return info;
}

std::vector<std::string> ResultReader::history_names() const {
  const h5::Group& root = file_->root();
  if (!root.contains("history")) return {};
  return root.open_group("history").members();
}

std::vector<double> ResultReader::history_column(const std::string& name) const {
  return read_column<double>(file_->root().open_group("history"), name);
}

History ResultReader::history() const {
  History h;
  h.names = history_names();
  if (h.names.empty()) return h;
  const h5::Group g = file_->root().open_group("history");
  for (const std::string& name : h.names) {
    const h5::Dataset ds = g.open_dataset(name);
    h.columns.push_back(ds.read<double>(nullptr, 1));
    if (h.columns.back().size() != h.columns.front().size()) {
      bad_layout(ds.path(), "history columns differ in length");
    }
    h.units.push_back(ds.has_attribute("unit") ? ds.string_attribute("unit") : "");
  }
  return h;
}

BodyTable ResultReader::bodies() const {
  const h5::Group g = file_->root().open_group("bodies");
  BodyTable b;
  b.mass = read_column<double>(g, "mass");
  const std::size_t n = b.mass.size();
  b.volume = read_column<double>(g, "volume", n);
  b.inertia = read_vec3(g, "inertia", n);
  b.cluster = read_column<std::int64_t>(g, "cluster", n);
  b.shape = read_column<std::int32_t>(g, "shape", n);

  const h5::Group shapes = g.open_group("shapes");
  const std::size_t count = shapes.members().size();
  for (std::size_t k = 0; k < count; ++k) {
    // open_group names the missing "<k>" if the members are not exactly 0..K-1.
    const h5::Group sg = shapes.open_group(std::to_string(k));
    ShapeRecord s;
    s.kind = sg.string_attribute("kind");
    s.radius = sg.double_attribute("radius");
    s.vertices = read_vec3(sg, "vertices");
    const auto indices = read_column<std::int32_t>(sg, "faces");
    const auto offsets = read_column<std::int32_t>(sg, "face_offsets");
    if (offsets.empty() || offsets.front() != 0 ||
        static_cast<std::size_t>(offsets.back()) != indices.size()) {
      bad_layout(sg.path(), "face_offsets do not span faces");
    }
    for (std::size_t f = 0; f + 1 < offsets.size(); ++f) {
      if (offsets[f + 1] < offsets[f]) bad_layout(sg.path(), "face_offsets decrease");
      s.faces.emplace_back(indices.begin() + offsets[f], indices.begin() + offsets[f + 1]);
    }
    b.shapes.push_back(std::move(s));
  }
  for (std::int32_t k : b.shape) {
    if (k < 0 || static_cast<std::size_t>(k) >= count) {
      bad_layout(g.child_path("shape"), "index " + std::to_string(k) + " outside the " +
                                            std::to_string(count) + " shapes");
    }
  }
  return b;
}

std::vector<int> ResultReader::snapshot_indices() const {
  const h5::Group& root = file_->root();
  if (!root.contains("snapshots")) return {};
  const h5::Group g = root.open_group("snapshots");
  std::vector<int> out;
  for (const std::string& name : g.members()) {
    if (name.size() != 6 || name.find_first_not_of("0123456789") != std::string::npos) {
      bad_layout(g.child_path(name), "not a snapshot name (6 digits)");
    }
    out.push_back(std::stoi(name));
  }
  std::sort(out.begin(), out.end());
  return out;
}

Snapshot ResultReader::snapshot(int index) const {
  return read_state(file_->root().open_group("snapshots").open_group(snapshot_name(index)));
}

bool ResultReader::has_final() const { return file_->root().contains("final"); }

Snapshot ResultReader::final_state() const { return read_state(file_->root().open_group("final")); }

std::optional<WallTable> ResultReader::walls() const {
  const h5::Group& root = file_->root();
  if (!root.contains("walls")) return std::nullopt;
  const h5::Group g = root.open_group("walls");
  WallTable w;
  w.kind = read_column<std::int8_t>(g, "kind");
  const std::size_t nw = w.kind.size();
  const nlohmann::json names = parse_json_attribute(g, "names");
  if (!names.is_array() || names.size() != nw) bad_layout(g.path(), "attribute 'names' is not an array of the walls");
  for (const auto& n : names) w.names.push_back(n.is_string() ? n.get<std::string>() : n.dump());
  w.normal = read_vec3(g, "normal", nw);
  w.axis = read_vec3(g, "axis", nw);
  w.radius = read_column<double>(g, "radius", nw);
  w.point_wall = read_column<std::int32_t>(g, "point_wall");
  const std::size_t q = w.point_wall.size();
  std::vector<hsize_t> dims;
  const std::vector<std::int32_t> flat = g.open_dataset("triangles").read<std::int32_t>(&dims, 2);
  if (dims[1] != 3) bad_layout(g.child_path("triangles"), "not U x 3");
  for (std::size_t t = 0; t < dims[0]; ++t) {
    const std::array<std::int32_t, 3> tri = {flat[3 * t], flat[3 * t + 1], flat[3 * t + 2]};
    for (const std::int32_t i : tri)
      if (i < 0 || static_cast<std::size_t>(i) >= q)
        bad_layout(g.child_path("triangles"), "point index " + std::to_string(i) + " outside the " +
                                                  std::to_string(q) + " points");
    w.triangles.push_back(tri);
  }
  for (const std::int32_t k : w.point_wall)
    if (k < 0 || static_cast<std::size_t>(k) >= nw) bad_layout(g.child_path("point_wall"), "names no wall");
  return w;
}

std::optional<MeshTable> ResultReader::mesh() const {
  const h5::Group& root = file_->root();
  if (!root.contains("mesh")) return std::nullopt;
  const h5::Group g = root.open_group("mesh");
  MeshTable m;
  m.point_body = read_column<std::int32_t>(g, "point_body");
  const std::size_t p = m.point_body.size();
  m.point_vertex = read_column<std::int32_t>(g, "point_vertex", p);
  m.body_points = read_vec3(g, "body_points", p);
  m.point_cluster = read_column<std::int32_t>(g, "point_cluster", p);
  m.first_point = read_column<std::int32_t>(g, "first_point");
  if (m.first_point.empty() || m.first_point.front() != 0 ||
      static_cast<std::size_t>(m.first_point.back()) != p) {
    bad_layout(g.child_path("first_point"), "does not span the " + std::to_string(p) + " points");
  }
  std::vector<hsize_t> dims;
  const std::vector<std::int32_t> flat = g.open_dataset("triangles").read<std::int32_t>(&dims, 2);
  if (dims[1] != 3) bad_layout(g.child_path("triangles"), "not T x 3");
  for (std::size_t t = 0; t < dims[0]; ++t) {
    const std::array<std::int32_t, 3> tri = {flat[3 * t], flat[3 * t + 1], flat[3 * t + 2]};
    for (const std::int32_t i : tri) {
      if (i < 0 || static_cast<std::size_t>(i) >= p) {
        bad_layout(g.child_path("triangles"), "point index " + std::to_string(i) + " outside the " +
                                                  std::to_string(p) + " points");
      }
    }
    m.triangles.push_back(tri);
  }
  return m;
}

std::vector<BondBreak> ResultReader::bond_breaks() const {
  const h5::Group& root = file_->root();
  if (!root.contains("events") || !root.open_group("events").contains("bond_breaks")) return {};
  const h5::Group g = root.open_group("events").open_group("bond_breaks");
  const auto time = read_column<double>(g, "time");
  const std::size_t n = time.size();
  const auto step = read_column<std::int64_t>(g, "step", n);
  const auto cluster = read_column<std::int64_t>(g, "cluster", n);
  const auto sector_a = read_column<std::int32_t>(g, "sector_a", n);
  const auto sector_b = read_column<std::int32_t>(g, "sector_b", n);
  const auto fI = read_column<double>(g, "fI_ratio", n);
  const auto fII = read_column<double>(g, "fII_ratio", n);
  std::vector<BondBreak> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = {time[i], step[i], cluster[i], sector_a[i], sector_b[i], fI[i], fII[i]};
  }
  return out;
}

BondTable ResultReader::bonds() const {
  const h5::Group& root = file_->root();
  BondTable t;
  if (!root.contains("bonds")) return t;
  const h5::Group g = root.open_group("bonds");
  t.interface = read_column<std::int32_t>(g, "interface");
  const std::size_t n = t.interface.size();
  t.body_a = read_column<std::int32_t>(g, "body_a", n);
  t.body_b = read_column<std::int32_t>(g, "body_b", n);
  t.vertex_a = read_column<std::int32_t>(g, "vertex_a", n);
  t.vertex_b = read_column<std::int32_t>(g, "vertex_b", n);
  t.fI_star = read_column<double>(g, "fI_star", n);
  t.fII_star = read_column<double>(g, "fII_star", n);
  return t;
}

std::optional<nlohmann::json> ResultReader::summary() const {
  const h5::Group& root = file_->root();
  if (!root.has_attribute("summary")) return std::nullopt;
  return parse_json_attribute(root, "summary");
}

}  // namespace tube
