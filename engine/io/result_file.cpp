#include "io/result_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "io/hdf5.hpp"

namespace tube {

namespace {

// Root attributes with a fixed meaning; RootInfo::extra may not reuse them.
const std::set<std::string> kReservedRootAttributes = {
    "format", "format_version", "run_id", "kind", "engine_version", "spec", "summary"};

std::string snapshot_name(int index) {
  // Six digits so that name order is time order in every HDF5 viewer.
  if (index < 0 || index > 999999) {
    throw std::invalid_argument("result file: snapshot index " + std::to_string(index) +
                                " outside 0..999999");
  }
  std::string s = std::to_string(index);
  return std::string(6 - s.size(), '0') + s;
}

// Compact JSON text. Non-finite numbers become null (nlohmann's choice; JSON has
// no NaN) and invalid UTF-8 is replaced rather than thrown at the last moment.
std::string json_text(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void require_rows(std::size_t n, std::size_t expected, const std::string& what,
                  const std::string& where) {
  if (n != expected) {
    throw std::invalid_argument("result file: " + where + ": " + what + " has " +
                                std::to_string(n) + " rows, expected " + std::to_string(expected));
  }
}

// ---- writing (N x 3 and N x 4 arrays are flattened row-major)

void write_matrix(const h5::Group& g, const std::string& name, const std::vector<double>& flat,
                  std::size_t cols) {
  const hsize_t dims[2] = {flat.size() / cols, cols};
  g.write<double>(name, flat, dims);
}

void write_vec3(const h5::Group& g, const std::string& name, const std::vector<Vec3>& rows) {
  std::vector<double> flat;
  flat.reserve(3 * rows.size());
  for (const Vec3& v : rows) flat.insert(flat.end(), {v.x(), v.y(), v.z()});
  write_matrix(g, name, flat, 3);
}

void write_quat(const h5::Group& g, const std::string& name, const std::vector<Quat>& rows) {
  std::vector<double> flat;
  flat.reserve(4 * rows.size());
  // w first: the order of the paper and of most viewers (Eigen stores x, y, z, w).
  for (const Quat& q : rows) flat.insert(flat.end(), {q.w(), q.x(), q.y(), q.z()});
  write_matrix(g, name, flat, 4);
}

// Input is checked in full before a group is created, so a rejected call leaves
// the file as it was (and can be retried with corrected data).
void check_state(const Snapshot& s, const std::string& where) {
  const std::size_t n = s.position.size();
  require_rows(s.orientation.size(), n, "orientation", where);
  require_rows(s.velocity.size(), n, "velocity", where);
  require_rows(s.angular_velocity.size(), n, "angular_velocity", where);
  require_rows(s.cluster.size(), n, "cluster", where);
  if (s.fragment) require_rows(s.fragment->size(), n, "fragment", where);
  if (s.broken) require_rows(s.broken->size(), n, "broken", where);
}

void check_bodies(const BodyTable& b) {
  const std::size_t n = b.mass.size();
  require_rows(b.volume.size(), n, "volume", "/bodies");
  require_rows(b.inertia.size(), n, "inertia", "/bodies");
  require_rows(b.cluster.size(), n, "cluster", "/bodies");
  require_rows(b.shape.size(), n, "shape", "/bodies");
  for (std::int32_t k : b.shape) {
    if (k < 0 || static_cast<std::size_t>(k) >= b.shapes.size()) {
      throw std::invalid_argument("result file: /bodies: shape index " + std::to_string(k) +
                                  " outside the " + std::to_string(b.shapes.size()) + " shapes");
    }
  }
  for (std::size_t k = 0; k < b.shapes.size(); ++k) {
    const ShapeRecord& s = b.shapes[k];
    for (const std::vector<int>& face : s.faces) {
      for (int v : face) {
        if (v < 0 || static_cast<std::size_t>(v) >= s.vertices.size()) {
          throw std::invalid_argument("result file: /bodies/shapes/" + std::to_string(k) +
                                      ": face vertex " + std::to_string(v) + " outside the " +
                                      std::to_string(s.vertices.size()) + " vertices");
        }
      }
    }
  }
}

void write_state(const h5::Group& g, const Snapshot& s) {
  g.set_attribute("time", s.time);
  g.set_attribute("step", s.step);
  write_vec3(g, "position", s.position);
  write_quat(g, "orientation", s.orientation);
  write_vec3(g, "velocity", s.velocity);
  write_vec3(g, "angular_velocity", s.angular_velocity);
  g.write("cluster", s.cluster);
  if (s.bond_state) g.write("bond_state", *s.bond_state);
  if (s.fragment) g.write("fragment", *s.fragment);
  if (s.broken) g.write("broken", *s.broken);
  if (s.mesh) {
    const hsize_t dims[2] = {s.mesh->points.size() / 3, 3};
    g.write<float>("mesh_points", s.mesh->points, dims);
    g.write<float>("mesh_velocity", s.mesh->velocity, dims);
    g.write("mesh_fragment", s.mesh->fragment);
    g.write("mesh_broken", s.mesh->broken);
  }
  if (s.walls) {
    write_vec3(g, "wall_position", s.walls->position);
    write_vec3(g, "wall_velocity", s.walls->velocity);
    write_vec3(g, "wall_force", s.walls->force);
    const hsize_t dims[2] = {s.walls->mesh_points.size() / 3, 3};
    g.write<float>("wall_mesh_points", s.walls->mesh_points, dims);
  }
}

// ---- reading (shape and row counts are checked: a wrong file is an error, not UB)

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

// fsync a file or directory by path. Directories are best effort: some file
// systems refuse fsync on them, and the rename has already happened by then.
void fsync_path(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), O_RDONLY | (directory ? O_DIRECTORY : 0));
  if (fd < 0) {
    if (directory) return;
    throw std::runtime_error("result file: cannot open '" + path +
                             "' to sync: " + std::strerror(errno));
  }
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && !directory) {
    throw std::runtime_error("result file: cannot sync '" + path + "': " + std::strerror(err));
  }
}

}  // namespace

// ======================================================================= writer

ResultWriter::ResultWriter(std::string path) : path_(std::move(path)), tmp_path_(path_ + ".tmp") {
  if (path_.empty()) throw std::invalid_argument("result file: empty path");
  file_ = std::make_unique<h5::File>(h5::File::create(tmp_path_));
}

ResultWriter::~ResultWriter() {
  if (committed_) return;
  file_.reset();  // closes (errors are moot: the file is going away)
  std::error_code ec;
  std::filesystem::remove(tmp_path_, ec);
}

const h5::File& ResultWriter::file() const {
  if (!file_) {
    throw std::logic_error("result file '" + path_ + "': already committed (or commit failed)");
  }
  return *file_;
}

void ResultWriter::write_root(const RootInfo& info) {
  const h5::Group& root = file().root();
  root.set_attribute("format", kResultFormat);
  root.set_attribute("format_version", kResultFormatVersion);
  root.set_attribute("run_id", info.run_id);
  root.set_attribute("kind", info.kind);
  root.set_attribute("engine_version", info.engine_version);
  root.set_attribute("spec", json_text(info.spec));
  for (const auto& [name, value] : info.extra) {
    if (kReservedRootAttributes.count(name) != 0) {
      throw std::invalid_argument("result file: extra root attribute '" + name + "' is reserved");
    }
    root.set_attribute(name, value);
  }
}

void ResultWriter::write_bodies(const BodyTable& b) {
  check_bodies(b);
  const h5::Group g = file().root().create_group("bodies");
  g.write("mass", b.mass);
  g.write("volume", b.volume);
  write_vec3(g, "inertia", b.inertia);
  g.write("cluster", b.cluster);
  g.write("shape", b.shape);
  std::vector<std::int32_t> index(b.mass.size());
  for (std::size_t i = 0; i < index.size(); ++i) index[i] = static_cast<std::int32_t>(i);
  g.write("index", index);

  const h5::Group shapes = g.create_group("shapes");
  for (std::size_t k = 0; k < b.shapes.size(); ++k) {
    const ShapeRecord& s = b.shapes[k];
    const h5::Group sg = shapes.create_group(std::to_string(k));
    sg.set_attribute("kind", s.kind);
    sg.set_attribute("radius", s.radius);
    write_vec3(sg, "vertices", s.vertices);
    std::vector<std::int32_t> indices;
    std::vector<std::int32_t> offsets = {0};
    for (const std::vector<int>& face : s.faces) {
      indices.insert(indices.end(), face.begin(), face.end());
      offsets.push_back(static_cast<std::int32_t>(indices.size()));
    }
    sg.write("faces", indices);
    sg.write("face_offsets", offsets);
  }
}

void ResultWriter::write_history(const std::vector<std::string>& names,
                                 const std::vector<std::vector<double>>& columns) {
  write_history(names, columns, std::vector<std::string>(names.size()));
}

void ResultWriter::write_history(const std::vector<std::string>& names,
                                 const std::vector<std::vector<double>>& columns,
                                 const std::vector<std::string>& units) {
  if (columns.size() != names.size() || units.size() != names.size()) {
    throw std::invalid_argument("result file: history has " + std::to_string(names.size()) +
                                " names, " + std::to_string(columns.size()) + " columns and " +
                                std::to_string(units.size()) + " units");
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    // A '/' would silently create nested groups; "." is the group itself.
    if (name.empty() || name == "." || name.find('/') != std::string::npos) {
      throw std::invalid_argument("result file: invalid history column name '" + name + "'");
    }
    if (!seen.insert(name).second) {
      throw std::invalid_argument("result file: history column '" + name + "' given twice");
    }
    if (columns[i].size() != columns[0].size()) {
      throw std::invalid_argument("result file: history column '" + name + "' has " +
                                  std::to_string(columns[i].size()) + " rows, '" + names[0] +
                                  "' has " + std::to_string(columns[0].size()));
    }
  }
  // Checked in full before anything is written, so a bad call leaves no half group.
  const h5::Group g = file().root().create_group("history");
  for (std::size_t i = 0; i < names.size(); ++i) {
    const h5::Dataset ds = g.write(names[i], columns[i]);
    if (!units[i].empty()) ds.set_attribute("unit", units[i]);
  }
}

void ResultWriter::check_mesh_state(const Snapshot& s, const std::string& where) const {
  if (!s.mesh) return;
  if (!mesh_points_) {
    throw std::invalid_argument("result file: " + where + " has a mesh state but /mesh is not written");
  }
  const std::size_t p = *mesh_points_;
  require_rows(s.mesh->points.size(), 3 * p, "mesh_points (3 x P values)", where);
  require_rows(s.mesh->velocity.size(), 3 * p, "mesh_velocity (3 x P values)", where);
  require_rows(s.mesh->fragment.size(), p, "mesh_fragment", where);
  require_rows(s.mesh->broken.size(), p, "mesh_broken", where);
}

void ResultWriter::check_walls_state(const Snapshot& s, const std::string& where) const {
  if (!s.walls) return;
  if (!walls_) {
    throw std::invalid_argument("result file: " + where + " has wall states but /walls is not written");
  }
  const auto [nw, q] = *walls_;
  require_rows(s.walls->position.size(), nw, "wall_position", where);
  require_rows(s.walls->velocity.size(), nw, "wall_velocity", where);
  require_rows(s.walls->force.size(), nw, "wall_force", where);
  require_rows(s.walls->mesh_points.size(), 3 * q, "wall_mesh_points (3 x Q values)", where);
}

void ResultWriter::write_walls(const WallTable& w) {
  const std::size_t nw = w.kind.size(), q = w.point_wall.size();
  require_rows(w.names.size(), nw, "names", "/walls");
  require_rows(w.normal.size(), nw, "normal", "/walls");
  require_rows(w.axis.size(), nw, "axis", "/walls");
  require_rows(w.radius.size(), nw, "radius", "/walls");
  for (const std::int32_t k : w.point_wall) {
    if (k < 0 || static_cast<std::size_t>(k) >= nw)
      throw std::invalid_argument("result file: /walls: point_wall " + std::to_string(k) + " outside the " +
                                  std::to_string(nw) + " walls");
  }
  for (std::size_t t = 0; t < w.triangles.size(); ++t) {
    for (const std::int32_t i : w.triangles[t]) {
      if (i < 0 || static_cast<std::size_t>(i) >= q)
        throw std::invalid_argument("result file: /walls: triangle " + std::to_string(t) + " uses point " +
                                    std::to_string(i) + " of " + std::to_string(q));
    }
  }
  const h5::Group g = file().root().create_group("walls");
  g.set_attribute("names", nlohmann::json(w.names).dump());
  g.write("kind", w.kind);
  write_vec3(g, "normal", w.normal);
  write_vec3(g, "axis", w.axis);
  g.write("radius", w.radius);
  std::vector<std::int32_t> flat;
  flat.reserve(3 * w.triangles.size());
  for (const auto& t : w.triangles) flat.insert(flat.end(), t.begin(), t.end());
  const hsize_t tdims[2] = {w.triangles.size(), 3};
  g.write<std::int32_t>("triangles", flat, tdims);
  g.write("point_wall", w.point_wall);
  walls_ = std::make_pair(nw, q);
}

void ResultWriter::write_mesh(const MeshTable& m) {
  const std::size_t p = m.point_count();
  require_rows(m.point_vertex.size(), p, "point_vertex", "/mesh");
  require_rows(m.body_points.size(), p, "body_points", "/mesh");
  require_rows(m.point_cluster.size(), p, "point_cluster", "/mesh");
  if (m.first_point.empty() || m.first_point.front() != 0 ||
      static_cast<std::size_t>(m.first_point.back()) != p) {
    throw std::invalid_argument("result file: /mesh: first_point does not span the " +
                                std::to_string(p) + " points");
  }
  const std::size_t n = m.first_point.size() - 1;
  for (std::size_t b = 0; b < n; ++b) {
    if (m.first_point[b + 1] < m.first_point[b] || static_cast<std::size_t>(m.first_point[b + 1]) > p) {
      throw std::invalid_argument("result file: /mesh: first_point decreases or leaves 0.." +
                                  std::to_string(p) + " at body " + std::to_string(b));
    }
    for (auto i = m.first_point[b]; i < m.first_point[b + 1]; ++i) {
      if (m.point_body[static_cast<std::size_t>(i)] != static_cast<std::int32_t>(b)) {
        throw std::invalid_argument("result file: /mesh: point " + std::to_string(i) +
                                    " lies in body " + std::to_string(b) + "'s range but names body " +
                                    std::to_string(m.point_body[static_cast<std::size_t>(i)]));
      }
    }
  }
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    for (const std::int32_t i : m.triangles[t]) {
      if (i < 0 || static_cast<std::size_t>(i) >= p) {
        throw std::invalid_argument("result file: /mesh: triangle " + std::to_string(t) +
                                    " uses point " + std::to_string(i) + " of " + std::to_string(p));
      }
    }
  }
  const h5::Group g = file().root().create_group("mesh");
  std::vector<std::int32_t> flat;
  flat.reserve(3 * m.triangles.size());
  for (const auto& t : m.triangles) flat.insert(flat.end(), t.begin(), t.end());
  const hsize_t tdims[2] = {m.triangles.size(), 3};
  g.write<std::int32_t>("triangles", flat, tdims);
  g.write("point_body", m.point_body);
  g.write("point_vertex", m.point_vertex);
  write_vec3(g, "body_points", m.body_points);
  g.write("point_cluster", m.point_cluster);
  g.write("first_point", m.first_point);
  mesh_points_ = p;
}

void ResultWriter::write_snapshot(int index, const Snapshot& snapshot) {
  const std::string name = snapshot_name(index);
  check_state(snapshot, "/snapshots/" + name);
  check_mesh_state(snapshot, "/snapshots/" + name);
  check_walls_state(snapshot, "/snapshots/" + name);
  const h5::Group& root = file().root();
  const h5::Group snapshots =
      root.contains("snapshots") ? root.open_group("snapshots") : root.create_group("snapshots");
  write_state(snapshots.create_group(name), snapshot);
}

void ResultWriter::write_final(const Snapshot& state) {
  check_state(state, "/final");
  check_mesh_state(state, "/final");
  check_walls_state(state, "/final");
  write_state(file().root().create_group("final"), state);
}

void ResultWriter::write_bond_breaks(const std::vector<BondBreak>& breaks) {
  const h5::Group& root = file().root();
  const h5::Group events =
      root.contains("events") ? root.open_group("events") : root.create_group("events");
  const h5::Group g = events.create_group("bond_breaks");
  // Column-wise: one dataset per field, as /history (pandas/h5py read them directly).
  std::vector<double> time, fI, fII;
  std::vector<std::int64_t> step, cluster;
  std::vector<std::int32_t> sector_a, sector_b;
  for (const BondBreak& b : breaks) {
    time.push_back(b.time);
    step.push_back(b.step);
    cluster.push_back(b.cluster);
    sector_a.push_back(b.sector_a);
    sector_b.push_back(b.sector_b);
    fI.push_back(b.fI_ratio);
    fII.push_back(b.fII_ratio);
  }
  g.write("time", time);
  g.write("step", step);
  g.write("cluster", cluster);
  g.write("sector_a", sector_a);
  g.write("sector_b", sector_b);
  g.write("fI_ratio", fI);
  g.write("fII_ratio", fII);
}

void ResultWriter::write_bonds(const BondTable& b) {
  const std::size_t m = b.interface.size();
  for (std::size_t len : {b.body_a.size(), b.body_b.size(), b.vertex_a.size(), b.vertex_b.size(),
                          b.fI_star.size(), b.fII_star.size()}) {
    if (len != m) throw std::invalid_argument("write_bonds: columns of different lengths");
  }
  const h5::Group g = file().root().create_group("bonds");
  g.write("interface", b.interface);
  g.write("body_a", b.body_a);
  g.write("body_b", b.body_b);
  g.write("vertex_a", b.vertex_a);
  g.write("vertex_b", b.vertex_b);
  g.write("fI_star", b.fI_star);
  g.write("fII_star", b.fII_star);
}

void ResultWriter::write_summary(const nlohmann::json& summary) {
  file().root().set_attribute("summary", json_text(summary));
}

void ResultWriter::commit() {
  file();  // throws when already committed
  // Taken out of file_ first: whatever fails below, no later write can reach a
  // half-closed file, and the destructor (committed_ still false) removes the .tmp.
  const std::unique_ptr<h5::File> f = std::move(file_);
  f->close();
  fsync_path(tmp_path_, false);
  std::filesystem::rename(tmp_path_, path_);
  committed_ = true;
  const std::filesystem::path dir = std::filesystem::path(path_).parent_path();
  fsync_path(dir.empty() ? "." : dir.string(), true);
}

// ======================================================================= reader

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
