// ResultWriter (result_file.hpp): result.h5 written to a temporary name, every
// table checked against the bodies' count, committed atomically.
#include <algorithm>
#include <filesystem>
#include <set>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/hdf5.hpp"
#include "io/result_file.hpp"
#include "io/result_names.hpp"

namespace tube {

namespace {

using result_detail::kReservedRootAttributes;
using result_detail::snapshot_name;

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

}  // namespace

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
  commit_file_atomically(tmp_path_, path_, "result file");
  committed_ = true;
}

}  // namespace tube
