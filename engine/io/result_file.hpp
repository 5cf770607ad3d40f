// result.h5: the complete, downloadable record of one run (DESIGN.md section 7).
//
// Layout (format "tube-dem-result", format_version 1). Shapes are (rows x columns),
// row-major; N bodies, M bonds, K shapes, B bond breaks. SI units.
//
//   /                      attributes: format, format_version (int64), run_id, kind,
//                          engine_version, spec (JSON text), summary (JSON text, when
//                          written), and any extra string attributes (git_revision, ...)
//   /history/<column>      (T) float64 each, same length, in column order; attribute
//                          `unit` when given
//   /bodies/mass           (N) float64, kg
//   /bodies/volume         (N) float64, m^3
//   /bodies/inertia        (N x 3) float64, principal moments, kg m^2
//   /bodies/cluster        (N) int64, cluster (tube) index, -1 = no cluster
//   /bodies/shape          (N) int32, index k into /bodies/shapes
//   /bodies/index          (N) int32, 0 .. N-1 (the Polyvertex connectivity of the
//                          body centres in result.xdmf; absent in older files)
//   /bodies/shapes/<k>/    attributes kind (string), radius (float64, rounding radius m)
//       vertices           (nv x 3) float64, core vertices in the body frame, m
//       faces              (sum of face sizes) int32, vertex indices of all faces,
//                          each counter-clockwise seen from outside, concatenated
//       face_offsets       (nf + 1) int32: face f is faces[face_offsets[f] ..
//                          face_offsets[f+1]) (CSR layout; a sphere has nf = 0)
//   /snapshots/<nnnnnn>/   index zero-padded to 6 digits; attributes time (float64, s),
//                          step (int64); datasets as /final
//   /final/                attributes time, step; datasets
//       position           (N x 3) float64, centre of mass, world frame, m
//       orientation        (N x 4) float64, unit quaternion body -> world as w, x, y, z
//       velocity           (N x 3) float64, m/s
//       angular_velocity   (N x 3) float64, world frame, rad/s
//       cluster            (N) int64, as /bodies/cluster at that time
//       bond_state         (M) int8, only when the run has bonds: 1 = the bond's
//                          interface is intact, 0 = broken (World::interfaces())
//       fragment           (N) int64, fragment of each body: connected components of
//                          the bodies joined by intact bonds, numbered 0.. in order of
//                          their lowest body (io/fragments.hpp); a body without
//                          intact bonds is a fragment of its own
//       broken             (N) int8, 1 when the body's cluster has a broken bond (the
//                          paper's broken cluster; a body of no cluster: a bond of its
//                          own is broken), else 0
//       mesh_points        (P x 3) float32, /mesh points in the world frame at that
//                          time, m: position + R(orientation) . /mesh/body_points
//       mesh_velocity      (P x 3) float32, rigid-body velocity of each mesh point,
//                          v + omega x (R . body_point), m/s
//       mesh_fragment      (P) int32, `fragment` of each point's body
//       mesh_broken        (P) int8, `broken` of each point's body
//                          (mesh_* only with /mesh, i.e. the spec's output.mesh;
//                          fragment .. mesh_broken, /mesh and /bodies/index came
//                          with result.xdmf: older files lack them and readers
//                          accept that, so format_version stays 1)
//       wall_position      (W x 3) float64, each wall's point at that time (a
//                          plane's point, a cylinder's axis point; walls only
//                          translate), world frame, m
//       wall_velocity      (W x 3) float64, its imposed velocity, m/s
//       wall_force         (W x 3) float64, the force the bodies exert on it, N
//       wall_mesh_points   (Q x 3) float32, the /walls surface at that time, m
//                          (wall_* only with /walls: files before it lack them)
//   /bonds/                (M) one row per bond, in World order (the order of
//                          bond_state): interface (int32), body_a, body_b (int32),
//                          vertex_a, vertex_b (int32, core vertex indices of each body's
//                          shape), fI_star, fII_star (float64, yield forces of the
//                          bond, N; per interface, so equal within one)
//   /mesh/                 (when output.mesh) triangle surface of every body for
//                          viewers (result.xdmf; observe/surface_mesh.hpp): each
//                          polyhedral core with its face planes pushed out by the
//                          rounding radius (not the bare core; rounded edges drawn
//                          sharp), faces fan-triangulated; a sphere as an icosahedron
//                          with its vertices on the sphere. P points, each of one
//                          body, in body order; T triangles.
//       triangles          (T x 3) int32, point indices, CCW seen from outside
//       point_body         (P) int32, body of each point
//       point_vertex       (P) int32, core vertex (of its body's shape) it is made from
//       body_points        (P x 3) float64, each point in its body's frame, m
//       point_cluster      (P) int32, /bodies/cluster of each point's body (clusters
//                          are set up once and never change during a run)
//       first_point        (N + 1) int32, body b owns points first_point[b] ..
//                          first_point[b+1] - 1
//   /walls/                the run's W walls, for viewers (result.xdmf, the web
//                          page); attribute `names` (JSON array of the wall names)
//       kind               (W) int8, 0 = plane, 1 = cylinder
//       normal             (W x 3) float64, a plane's unit normal towards the side it
//                          holds bodies on
//       axis               (W x 3) float64, a cylinder's unit axis
//       radius             (W) float64, a cylinder's radius, m (0 for a plane)
//       triangles          (U x 3) int32, the walls drawn as triangles, indices into
//                          each state's wall_mesh_points: a plane as a disc of 48
//                          segments (centred on a cylinder's axis parallel to its
//                          normal, radius 1.1 x that cylinder's; else on the bodies,
//                          radius 0.6 x their bounding box diagonal), a cylinder as
//                          an open tube of 48 segments from the plane walls closing
//                          it (or the bodies' lowest point) to the bodies' highest
//                          point plus half its radius (no higher than a plane
//                          closing it above): the extent is recomputed per state
//       point_wall         (Q) int32, the wall of each mesh point
//   /events/bond_breaks/   one row per broken interface (its 4 bonds break together);
//                          datasets of length B (zero-length when none broke):
//       time (float64, s), step (int64), cluster (int64), sector_a, sector_b (int32,
//       the two sectors' indices within the cluster), fI_ratio (f_I / f_I*),
//       fII_ratio (|f_II| / f_II*) (float64)
//
// A file is complete or absent: ResultWriter writes to `<path>.tmp` and renames on
// commit(). Observers compute these values; this file only records them. Once it is
// committed, `dem run` writes result.xdmf beside it (io/xdmf.hpp), which shows the
// snapshots and /final in ParaView through /mesh and the datasets above.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace tube {

inline constexpr const char* kResultFormat = "tube-dem-result";
inline constexpr std::int64_t kResultFormatVersion = 1;

// Root attributes. `format` and `format_version` are implied.
struct RootInfo {
  std::string run_id;
  std::string kind;  // "deposition", "radial", "oedometer", ...
  std::string engine_version;
  nlohmann::json spec;  // the run spec with defaults applied; stored as compact text
  std::map<std::string, std::string> extra;  // further string attributes (git_revision, ...)
};

// Geometry of one shape, enough to redraw a body: a convex core swept by a sphere.
struct ShapeRecord {
  std::string kind;                     // "sphere", "box", "shell_sector", ...
  double radius = 0;                    // rounding radius r (m)
  std::vector<Vec3> vertices;           // (nv) core vertices, body frame (m)
  std::vector<std::vector<int>> faces;  // (nf) vertex indices, CCW seen from outside
};

// Per-body constants. All per-body vectors have the same length N.
struct BodyTable {
  std::vector<double> mass;           // (N) kg
  std::vector<double> volume;         // (N) m^3
  std::vector<Vec3> inertia;          // (N) principal moments, kg m^2
  std::vector<std::int64_t> cluster;  // (N) cluster index, -1 = none
  std::vector<std::int32_t> shape;    // (N) index into `shapes`
  std::vector<ShapeRecord> shapes;    // (K)
};

// The state of every body at one time. All per-body vectors have the same length N.
struct Snapshot {
  double time = 0;  // s
  std::int64_t step = 0;
  std::vector<Vec3> position;          // (N) centre of mass, world frame, m
  std::vector<Quat> orientation;       // (N) body -> world; stored as w, x, y, z
  std::vector<Vec3> velocity;          // (N) m/s
  std::vector<Vec3> angular_velocity;  // (N) world frame, rad/s
  std::vector<std::int64_t> cluster;   // (N) cluster index, -1 = none
  // (M) per-bond state; absent for runs without bonds (an empty vector that is
  // present means "bonded run, zero bonds" and is written as a zero-length dataset).
  std::optional<std::vector<std::int8_t>> bond_state;
  // (N) fragment label and broken-cluster flag per body; absent in older files.
  std::optional<std::vector<std::int64_t>> fragment;
  std::optional<std::vector<std::int8_t>> broken;
  // The /mesh surface at this time; absent in older files. Needs write_mesh first.
  struct Mesh {
    std::vector<float> points;             // (P x 3) row-major, world frame, m
    std::vector<float> velocity;           // (P x 3) row-major, m/s
    std::vector<std::int32_t> fragment;    // (P)
    std::vector<std::int8_t> broken;       // (P)
  };
  std::optional<Mesh> mesh;
  // The walls at this time (in /walls order); absent in older files.
  struct Walls {
    std::vector<Vec3> position;  // (W) m
    std::vector<Vec3> velocity;  // (W) m/s
    std::vector<Vec3> force;     // (W) N
    std::vector<float> mesh_points;  // (Q x 3) row-major, m; empty until derived
  };
  std::optional<Walls> walls;
};

// The static part of the walls (/walls above).
struct WallTable {
  std::vector<std::string> names;                      // (W)
  std::vector<std::int8_t> kind;                       // (W) 0 plane, 1 cylinder
  std::vector<Vec3> normal, axis;                      // (W)
  std::vector<double> radius;                          // (W) m
  std::vector<std::array<std::int32_t, 3>> triangles;  // (U)
  std::vector<std::int32_t> point_wall;                // (Q)
};

// The static part of the surface mesh (/mesh above).
struct MeshTable {
  std::vector<std::array<std::int32_t, 3>> triangles;  // (T) point indices
  std::vector<std::int32_t> point_body;                // (P)
  std::vector<std::int32_t> point_vertex;              // (P)
  std::vector<Vec3> body_points;                       // (P) body frame, m
  std::vector<std::int32_t> point_cluster;             // (P)
  std::vector<std::int32_t> first_point;               // (N + 1)
  std::size_t point_count() const { return point_body.size(); }
};

struct BondBreak {
  double time = 0;  // s
  std::int64_t step = 0;
  std::int64_t cluster = -1;  // cluster (tube) index
  std::int32_t sector_a = 0;  // the two sectors of the bond, indices within the cluster
  std::int32_t sector_b = 0;
  double fI_ratio = 0;   // f_I / f_I* at failure (mode I)
  double fII_ratio = 0;  // |f_II| / f_II* at failure (mode II)
};

// The bonds of a run (M rows), see /bonds above.
struct BondTable {
  std::vector<std::int32_t> interface, body_a, body_b, vertex_a, vertex_b;
  std::vector<double> fI_star, fII_star;  // N
};

struct History {
  std::vector<std::string> names;            // column names, in order
  std::vector<std::vector<double>> columns;  // one per name, same length
  std::vector<std::string> units;            // one per name, "" when the file has none
};

namespace h5 {
class File;
}

// Writes result.h5. Each write_* method writes its group once (a second call for
// the same group throws; write_summary replaces). Errors throw std::runtime_error
// (HDF5 failures, naming the object) or std::invalid_argument (inconsistent input,
// e.g. columns or per-body vectors of different lengths). Input is checked before
// anything is written, so a rejected call leaves the file unchanged; an exception
// that ends the writer's life leaves only a .tmp, which the destructor removes.
// HDF5 (serial build) is not thread-safe: use writers and readers from one thread
// at a time.
class ResultWriter {
 public:
  // Creates `path + ".tmp"`, truncating any leftover from a crashed run.
  explicit ResultWriter(std::string path);
  ResultWriter(const ResultWriter&) = delete;
  ResultWriter& operator=(const ResultWriter&) = delete;
  // Without commit(): closes and removes the .tmp file, so `path` is never partial.
  ~ResultWriter();

  const std::string& path() const { return path_; }
  const std::string& temporary_path() const { return tmp_path_; }

  void write_root(const RootInfo& info);
  void write_bodies(const BodyTable& bodies);
  void write_history(const std::vector<std::string>& names,
                     const std::vector<std::vector<double>>& columns);
  // `units` has one entry per name; "" writes no `unit` attribute for that column.
  void write_history(const std::vector<std::string>& names,
                     const std::vector<std::vector<double>>& columns,
                     const std::vector<std::string>& units);
  // A snapshot with a mesh needs write_mesh() first, with the same point count.
  void write_snapshot(int index, const Snapshot& snapshot);
  void write_final(const Snapshot& state);
  void write_mesh(const MeshTable& mesh);
  // A state with walls needs write_walls() first, with the same wall and point counts.
  void write_walls(const WallTable& walls);
  void write_bond_breaks(const std::vector<BondBreak>& breaks);
  void write_bonds(const BondTable& bonds);
  void write_summary(const nlohmann::json& summary);

  // Closes the file, fsyncs it, renames it over `path` (atomic on POSIX: readers see
  // the old file or the new one) and fsyncs the directory so the rename is durable.
  // Further writes throw std::logic_error.
  void commit();

 private:
  const h5::File& file() const;

  std::string path_;
  std::string tmp_path_;
  void check_mesh_state(const Snapshot& s, const std::string& where) const;
  void check_walls_state(const Snapshot& s, const std::string& where) const;

  std::unique_ptr<h5::File> file_;  // null once commit() has started
  bool committed_ = false;          // renamed into place: nothing left to remove
  std::optional<std::size_t> mesh_points_;  // P, once write_mesh() has run
  std::optional<std::pair<std::size_t, std::size_t>> walls_;  // (W, Q), once write_walls() has run
};

// Reads result.h5. Opening checks the file exists, is HDF5, opens, and carries
// format == "tube-dem-result" with a format_version this reader knows; every failure
// (missing, corrupt, truncated, wrong layout) is a std::runtime_error naming the path.
class ResultReader {
 public:
  explicit ResultReader(const std::string& path);
  ResultReader(const ResultReader&) = delete;
  ResultReader& operator=(const ResultReader&) = delete;
  ResultReader(ResultReader&&) noexcept;
  ResultReader& operator=(ResultReader&&) noexcept;
  ~ResultReader();

  const std::string& path() const;
  std::int64_t format_version() const;
  // run_id, kind, engine_version, spec (parsed) and, in `extra`, every other string
  // attribute of the root except format and summary.
  RootInfo root() const;

  std::vector<std::string> history_names() const;  // in the order written
  std::vector<double> history_column(const std::string& name) const;
  History history() const;

  BodyTable bodies() const;

  std::vector<int> snapshot_indices() const;  // ascending
  Snapshot snapshot(int index) const;

  bool has_final() const;
  Snapshot final_state() const;

  // The /mesh group; nullopt for files written before it existed.
  std::optional<MeshTable> mesh() const;
  // The /walls group; nullopt for files written before it existed.
  std::optional<WallTable> walls() const;

  std::vector<BondBreak> bond_breaks() const;  // empty when the group is absent
  BondTable bonds() const;                      // empty when the group is absent

  std::optional<nlohmann::json> summary() const;

 private:
  std::unique_ptr<h5::File> file_;
};

}  // namespace tube
