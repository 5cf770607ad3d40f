// result.h5 writer and reader: every group round-trips bit for bit, a file is
// complete or absent, and every kind of bad file is a std::runtime_error naming it.
#include "temp_dir.hpp"
#include "io/result_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>

#include "io/hdf5.hpp"

namespace tube {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
class ResultFileTest : public ::testing::Test {
 protected:
  std::string file(const std::string& name) const { return tmp_.file(name); }

  test::TempDir tmp_{"tube-io-test"};
};

// Doubles compared by their bits: a round trip must not even flip a NaN payload
// or the sign of zero.
void expect_same_bits(double a, double b) {
  EXPECT_EQ(std::bit_cast<std::uint64_t>(a), std::bit_cast<std::uint64_t>(b)) << a << " vs " << b;
}
void expect_same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) expect_same_bits(a[i], b[i]);
}
void expect_same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) expect_same_bits(a[i][k], b[i][k]);
}
void expect_same_bits(const std::vector<Quat>& a, const std::vector<Quat>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 4; ++k) expect_same_bits(a[i].coeffs()[k], b[i].coeffs()[k]);
}

void expect_same(const Snapshot& a, const Snapshot& b) {
  expect_same_bits(a.time, b.time);
  EXPECT_EQ(a.step, b.step);
  expect_same_bits(a.position, b.position);
  expect_same_bits(a.orientation, b.orientation);
  expect_same_bits(a.velocity, b.velocity);
  expect_same_bits(a.angular_velocity, b.angular_velocity);
  EXPECT_EQ(a.cluster, b.cluster);
  EXPECT_EQ(a.bond_state, b.bond_state);
  EXPECT_EQ(a.fragment, b.fragment);
  EXPECT_EQ(a.broken, b.broken);
  ASSERT_EQ(a.mesh.has_value(), b.mesh.has_value());
  if (a.mesh) {
    EXPECT_EQ(a.mesh->points, b.mesh->points);  // float32 both ways: exact
    EXPECT_EQ(a.mesh->velocity, b.mesh->velocity);
    EXPECT_EQ(a.mesh->fragment, b.mesh->fragment);
    EXPECT_EQ(a.mesh->broken, b.mesh->broken);
  }
}

// Values with awkward bits: full-precision randoms, -0, subnormals, extremes.
std::vector<double> awkward_doubles(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> v(n);
  for (double& x : v) x = u(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20);
  const double specials[] = {-0.0, std::numeric_limits<double>::denorm_min(),
                             std::numeric_limits<double>::max(), 1.0 / 3.0};
  for (std::size_t i = 0; i < std::min<std::size_t>(n, 4); ++i) v[i] = specials[i];
  return v;
}

std::vector<Vec3> vec3s(std::size_t n, unsigned seed) {
  const std::vector<double> d = awkward_doubles(3 * n, seed);
  std::vector<Vec3> out(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = Vec3(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
  return out;
}

Snapshot make_state(std::size_t n, unsigned seed, bool bonds) {
  Snapshot s;
  s.time = 0.125 + seed * 1e-7;
  s.step = 1000 + seed;
  s.position = vec3s(n, seed);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  for (std::size_t i = 0; i < n; ++i) {
    s.orientation.push_back(Quat(g(rng), g(rng), g(rng), g(rng)).normalized());
    s.cluster.push_back(i % 3 == 0 ? -1 : static_cast<std::int64_t>(i / 12));
  }
  s.velocity = vec3s(n, seed + 1);
  s.angular_velocity = vec3s(n, seed + 2);
  if (bonds) s.bond_state = std::vector<std::int8_t>{0, 1, 2, -1, 127, -128};
  return s;
}

RootInfo make_root(const std::string& run_id) {
  RootInfo r;
  r.run_id = run_id;
  r.kind = "deposition";
  r.engine_version = "0.1.0";
  r.spec = {{"kind", "deposition"}, {"tubes", 12}, {"dt", 1e-6}, {"name", "d\u00e9p\u00f4t"}};
  r.extra = {{"git_revision", "abc1234"}, {"host", "lab-01"}};
  return r;
}

BodyTable make_bodies(std::size_t n) {
  BodyTable b;
  b.mass = awkward_doubles(n, 11);
  b.volume = awkward_doubles(n, 12);
  b.inertia = vec3s(n, 13);
  for (std::size_t i = 0; i < n; ++i) {
    b.cluster.push_back(i < 2 ? -1 : static_cast<std::int64_t>(i / 4));
    b.shape.push_back(i < 2 ? 0 : 1);
  }
  b.shapes.push_back({"sphere", 2e-3, {Vec3::Zero()}, {}});
  // A unit-ish tetrahedron, faces CCW from outside.
  b.shapes.push_back({"polyhedron",
                      0.5e-3,
                      {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)},
                      {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}});
  return b;
}

// Runs `f`, expects a std::runtime_error whose message contains `path`.
void expect_error_naming(const std::function<void()>& f, const std::string& path) {
  try {
    f();
    ADD_FAILURE() << "no exception for " << path;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a runtime_error: " << e.what();
  }
}

void write_minimal(const std::string& path, const std::string& run_id) {
  ResultWriter w(path);
  w.write_root(make_root(run_id));
  w.write_history({"step", "time"}, {{0, 1, 2}, {0, 0.5, 1}});
  w.commit();
}

TEST_F(ResultFileTest, RoundTripsEveryGroup) {
  const std::string path = file("result.h5");
  const RootInfo root = make_root("run-42");
  const BodyTable bodies = make_bodies(10);
  const std::vector<std::string> names = {"step", "time", "kinetic_energy", "void_ratio"};
  std::vector<std::vector<double>> columns = {
      {0, 100, 200}, {0, 1e-4, 2e-4}, awkward_doubles(3, 5), awkward_doubles(3, 6)};
  columns[3][1] = std::numeric_limits<double>::quiet_NaN();  // NaN survives in HDF5
  const std::vector<std::string> units = {"", "s", "J", ""};
  const Snapshot s0 = make_state(10, 1, true), s7 = make_state(10, 2, false);
  const Snapshot fin = make_state(10, 3, true);
  const std::vector<BondBreak> breaks = {{1e-3, 10, 0, 0, 1, 1.0000000000000002, 0.25},
                                         {2e-3, 20, 1, 11, 0, 0.5, 1.0},
                                         {3e-3, 30, 2, 5, 6, -0.0, 3.0}};
  const nlohmann::json summary = {{"bonds_broken_fraction", 0.125}, {"fragments", 3}};
  {
    ResultWriter w(path);
    w.write_root(root);
    w.write_bodies(bodies);
    w.write_history(names, columns, units);
    w.write_snapshot(7, s7);  // out of order on purpose
    w.write_snapshot(0, s0);
    w.write_final(fin);
    w.write_bond_breaks(breaks);
    w.write_summary(summary);
    EXPECT_TRUE(fs::exists(w.temporary_path()));
    EXPECT_FALSE(fs::exists(path));
    w.commit();
    EXPECT_FALSE(fs::exists(w.temporary_path()));
  }
  ASSERT_TRUE(fs::exists(path));

  const ResultReader r(path);
  EXPECT_EQ(r.format_version(), 1);
  const RootInfo root2 = r.root();
  EXPECT_EQ(root2.run_id, root.run_id);
  EXPECT_EQ(root2.kind, root.kind);
  EXPECT_EQ(root2.engine_version, root.engine_version);
  EXPECT_EQ(root2.spec, root.spec);
  EXPECT_EQ(root2.extra, root.extra);

  EXPECT_EQ(r.history_names(), names);  // column order, not name order
  const History h = r.history();
  EXPECT_EQ(h.names, names);
  EXPECT_EQ(h.units, units);
  ASSERT_EQ(h.columns.size(), columns.size());
  for (std::size_t i = 0; i < columns.size(); ++i) expect_same_bits(h.columns[i], columns[i]);
  expect_same_bits(r.history_column("kinetic_energy"), columns[2]);

  const BodyTable b = r.bodies();
  expect_same_bits(b.mass, bodies.mass);
  expect_same_bits(b.volume, bodies.volume);
  expect_same_bits(b.inertia, bodies.inertia);
  EXPECT_EQ(b.cluster, bodies.cluster);
  EXPECT_EQ(b.shape, bodies.shape);
  ASSERT_EQ(b.shapes.size(), bodies.shapes.size());
  for (std::size_t k = 0; k < b.shapes.size(); ++k) {
    EXPECT_EQ(b.shapes[k].kind, bodies.shapes[k].kind);
    expect_same_bits(b.shapes[k].radius, bodies.shapes[k].radius);
    expect_same_bits(b.shapes[k].vertices, bodies.shapes[k].vertices);
    EXPECT_EQ(b.shapes[k].faces, bodies.shapes[k].faces);
  }

  EXPECT_EQ(r.snapshot_indices(), (std::vector<int>{0, 7}));
  expect_same(r.snapshot(0), s0);
  expect_same(r.snapshot(7), s7);
  EXPECT_FALSE(r.snapshot(7).bond_state.has_value());
  ASSERT_TRUE(r.has_final());
  expect_same(r.final_state(), fin);

  const std::vector<BondBreak> breaks2 = r.bond_breaks();
  ASSERT_EQ(breaks2.size(), breaks.size());
  for (std::size_t i = 0; i < breaks.size(); ++i) {
    expect_same_bits(breaks2[i].time, breaks[i].time);
    EXPECT_EQ(breaks2[i].step, breaks[i].step);
    EXPECT_EQ(breaks2[i].cluster, breaks[i].cluster);
    EXPECT_EQ(breaks2[i].sector_a, breaks[i].sector_a);
    EXPECT_EQ(breaks2[i].sector_b, breaks[i].sector_b);
    expect_same_bits(breaks2[i].fI_ratio, breaks[i].fI_ratio);
    expect_same_bits(breaks2[i].fII_ratio, breaks[i].fII_ratio);
  }
  ASSERT_TRUE(r.summary().has_value());
  EXPECT_EQ(*r.summary(), summary);
}

TEST_F(ResultFileTest, LayoutFollowsTheContract) {
  // Checked through the raw wrappers, as a reader in another language would see it.
  const std::string path = file("result.h5");
  {
    ResultWriter w(path);
    w.write_root(make_root("r"));
    w.write_bodies(make_bodies(5));
    w.write_final(make_state(5, 1, true));
    w.write_snapshot(3, make_state(5, 2, false));
    w.commit();
  }
  h5::File f = h5::File::open_read_only(path);
  EXPECT_EQ(f.root().string_attribute("format"), "tube-dem-result");
  EXPECT_EQ(f.root().open_group("bodies").open_dataset("index").read<std::int32_t>(),
            (std::vector<std::int32_t>{0, 1, 2, 3, 4}));  // result.xdmf's Polyvertex connectivity
  EXPECT_EQ(f.root().int_attribute("format_version"), 1);
  const h5::Group fin = f.root().open_group("final");
  EXPECT_EQ(fin.open_dataset("position").dims(), (std::vector<hsize_t>{5, 3}));
  EXPECT_EQ(fin.open_dataset("orientation").dims(), (std::vector<hsize_t>{5, 4}));
  EXPECT_EQ(fin.open_dataset("bond_state").dims(), (std::vector<hsize_t>{6}));
  EXPECT_TRUE(f.root().open_group("snapshots").contains("000003"));
  // Quaternions stored w first.
  const Snapshot s = make_state(5, 1, true);
  const std::vector<double> q = fin.open_dataset("orientation").read<double>();
  expect_same_bits(q[0], s.orientation[0].w());
  expect_same_bits(q[1], s.orientation[0].x());
}

TEST_F(ResultFileTest, EmptyBondBreaksAreZeroLengthDatasets) {
  const std::string path = file("result.h5");
  {
    ResultWriter w(path);
    w.write_root(make_root("r"));
    w.write_bond_breaks({});
    w.commit();
  }
  EXPECT_TRUE(ResultReader(path).bond_breaks().empty());
  h5::File f = h5::File::open_read_only(path);
  const h5::Group g = f.root().open_group("events").open_group("bond_breaks");
  for (const char* name :
       {"time", "step", "cluster", "sector_a", "sector_b", "fI_ratio", "fII_ratio"}) {
    EXPECT_EQ(g.open_dataset(name).dims(), (std::vector<hsize_t>{0})) << name;
  }
}

TEST_F(ResultFileTest, AbsentOptionalGroupsReadAsEmpty) {
  const std::string path = file("result.h5");
  {
    ResultWriter w(path);
    w.write_root(make_root("r"));
    w.commit();
  }
  const ResultReader r(path);
  EXPECT_TRUE(r.history_names().empty());
  EXPECT_TRUE(r.snapshot_indices().empty());
  EXPECT_FALSE(r.has_final());
  EXPECT_TRUE(r.bond_breaks().empty());
  EXPECT_FALSE(r.summary().has_value());
  EXPECT_FALSE(r.mesh().has_value());
  expect_error_naming([&] { r.final_state(); }, "/final");
  expect_error_naming([&] { r.bodies(); }, "/bodies");
}

TEST_F(ResultFileTest, DestroyingWithoutCommitLeavesNothing) {
  const std::string path = file("result.h5");
  {
    ResultWriter w(path);
    w.write_root(make_root("r"));
    w.write_history({"step"}, {{1, 2, 3}});
    ASSERT_TRUE(fs::exists(path + ".tmp"));
  }
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(ResultFileTest, FailedWriteThenDestroyLeavesNothing) {
  const std::string path = file("result.h5");
  try {
    ResultWriter w(path);
    w.write_root(make_root("r"));
    w.write_history({"step", "time"}, {{1, 2, 3}, {1, 2}});  // throws
    w.commit();
  } catch (const std::invalid_argument&) {
  }
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_FALSE(fs::exists(path));
}

TEST_F(ResultFileTest, CommitReplacesAnExistingFile) {
  const std::string path = file("result.h5");
  write_minimal(path, "first");
  {
    ResultWriter w(path);
    w.write_root(make_root("second"));
    // Until commit the old file is untouched and readable.
    EXPECT_EQ(ResultReader(path).root().run_id, "first");
    w.commit();
  }
  EXPECT_EQ(ResultReader(path).root().run_id, "second");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST_F(ResultFileTest, StaleTemporaryFileIsTruncated) {
  const std::string path = file("result.h5");
  std::ofstream(path + ".tmp") << "left over by a crashed run";
  write_minimal(path, "r");
  EXPECT_EQ(ResultReader(path).root().run_id, "r");
}

TEST_F(ResultFileTest, WritesAfterCommitThrow) {
  ResultWriter w(file("result.h5"));
  w.write_root(make_root("r"));
  w.commit();
  EXPECT_THROW(w.write_summary({{"a", 1}}), std::logic_error);
  EXPECT_THROW(w.commit(), std::logic_error);
}

TEST_F(ResultFileTest, MissingFileThrowsNamingThePath) {
  const std::string path = file("nope.h5");
  expect_error_naming([&] { ResultReader r(path); }, path);
}

TEST_F(ResultFileTest, NonHdf5FileThrowsNamingThePath) {
  const std::string path = file("random.h5");
  {
    std::ofstream out(path, std::ios::binary);
    std::mt19937 rng(7);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>(rng()));
  }
  expect_error_naming([&] { ResultReader r(path); }, path);
}

TEST_F(ResultFileTest, TruncatedFileThrowsNamingThePath) {
  const std::string full = file("full.h5");
  {
    ResultWriter w(full);
    w.write_root(make_root("r"));
    w.write_bodies(make_bodies(200));
    w.write_final(make_state(200, 1, true));
    w.commit();
  }
  const std::string half = file("half.h5");
  {
    std::ifstream in(full, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_GT(bytes.size(), 1000u);
    std::ofstream(half, std::ios::binary).write(bytes.data(), bytes.size() / 2);
  }
  expect_error_naming(
      [&] {
        ResultReader r(half);
        r.final_state();  // in case opening alone were to succeed
      },
      half);
}

TEST_F(ResultFileTest, Hdf5FileWithoutFormatThrowsNamingThePath) {
  const std::string path = file("other.h5");
  {
    h5::File f = h5::File::create(path);
    f.root().set_attribute("kind", "deposition");
    f.close();
  }
  expect_error_naming([&] { ResultReader r(path); }, path);

  const std::string wrong = file("wrong.h5");
  {
    h5::File f = h5::File::create(wrong);
    f.root().set_attribute("format", "something-else");
    f.close();
  }
  expect_error_naming([&] { ResultReader r(wrong); }, wrong);

  const std::string future = file("future.h5");
  {
    h5::File f = h5::File::create(future);
    f.root().set_attribute("format", kResultFormat);
    f.root().set_attribute("format_version", std::int64_t{99});
    f.close();
  }
  expect_error_naming([&] { ResultReader r(future); }, future);
}

TEST_F(ResultFileTest, ReadsVariableLengthStrings) {
  // h5py writes str attributes as variable-length strings; the reader accepts them.
  const std::string path = file("h5py.h5");
  {
    h5::File f = h5::File::create(path);
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t attr = H5Acreate2(f.root().id(), "format", type, space, H5P_DEFAULT, H5P_DEFAULT);
    const char* text = "tube-dem-result";
    H5Awrite(attr, type, &text);
    H5Aclose(attr);
    H5Sclose(space);
    H5Tclose(type);
    f.root().set_attribute("format_version", std::int64_t{1});
    f.close();
  }
  EXPECT_EQ(ResultReader(path).format_version(), 1);
}

TEST_F(ResultFileTest, LargeSpecAttributeRoundTrips) {
  // Over HDF5's 64 KiB limit for compact attributes.
  const std::string path = file("result.h5");
  RootInfo root = make_root("r");
  root.spec["notes"] = std::string(200000, 'x');
  {
    ResultWriter w(path);
    w.write_root(root);
    w.commit();
  }
  EXPECT_EQ(ResultReader(path).root().spec, root.spec);
}

TEST_F(ResultFileTest, InconsistentInputThrows) {
  ResultWriter w(file("result.h5"));
  // History: unequal columns, count mismatches, bad or repeated names.
  EXPECT_THROW(w.write_history({"step", "time"}, {{1, 2, 3}, {1, 2}}), std::invalid_argument);
  EXPECT_THROW(w.write_history({"step", "time"}, {{1, 2}}), std::invalid_argument);
  EXPECT_THROW(w.write_history({"step"}, {{1}}, {"", "s"}), std::invalid_argument);
  EXPECT_THROW(w.write_history({"a/b"}, {{1}}), std::invalid_argument);
  EXPECT_THROW(w.write_history({"a", "a"}, {{1}, {2}}), std::invalid_argument);
  // Snapshots with per-body arrays of different lengths.
  Snapshot s = make_state(4, 1, false);
  s.velocity.pop_back();
  EXPECT_THROW(w.write_final(s), std::invalid_argument);
  EXPECT_THROW(w.write_snapshot(-1, make_state(4, 1, false)), std::invalid_argument);
  // Bodies: shape index out of range, face vertex out of range.
  BodyTable b = make_bodies(4);
  b.shape[0] = 5;
  EXPECT_THROW(w.write_bodies(b), std::invalid_argument);
  // Reserved names in the extra root attributes.
  RootInfo root = make_root("r");
  root.extra["format"] = "x";
  EXPECT_THROW(w.write_root(root), std::invalid_argument);
  // Writing the same snapshot twice is an HDF5 error naming the object.
  w.write_snapshot(1, make_state(4, 1, false));
  expect_error_naming([&] { w.write_snapshot(1, make_state(4, 1, false)); }, "/snapshots/000001");
}

// A mesh of two bodies (3 + 2 points) for the layout tests; not a real surface.
MeshTable make_mesh() {
  MeshTable m;
  m.triangles = {{0, 1, 2}, {3, 4, 3}};
  m.point_body = {0, 0, 0, 1, 1};
  m.point_vertex = {0, 1, 2, 0, 1};
  m.body_points = vec3s(5, 21);
  m.point_cluster = {-1, -1, -1, 7, 7};
  m.first_point = {0, 3, 5};
  return m;
}

Snapshot::Mesh make_mesh_state(std::size_t p, float seed) {
  Snapshot::Mesh m;
  for (std::size_t i = 0; i < 3 * p; ++i) {
    m.points.push_back(seed + 0.1f * static_cast<float>(i));
    m.velocity.push_back(-seed * static_cast<float>(i));
  }
  for (std::size_t i = 0; i < p; ++i) {
    m.fragment.push_back(static_cast<std::int32_t>(i / 3));
    m.broken.push_back(static_cast<std::int8_t>(i % 2));
  }
  return m;
}

TEST_F(ResultFileTest, MeshFragmentsAndMeshStatesRoundTrip) {
  const std::string path = file("result.h5");
  Snapshot s = make_state(2, 3, true);
  s.fragment = std::vector<std::int64_t>{0, 1};
  s.broken = std::vector<std::int8_t>{1, 0};
  s.mesh = make_mesh_state(5, 0.5f);
  Snapshot fin = make_state(2, 4, true);
  fin.fragment = std::vector<std::int64_t>{0, 0};
  fin.broken = std::vector<std::int8_t>{0, 0};
  fin.mesh = make_mesh_state(5, 2.5f);
  {
    ResultWriter w(path);
    w.write_root(make_root("m"));
    w.write_mesh(make_mesh());
    w.write_snapshot(0, s);
    w.write_final(fin);
    w.commit();
  }
  const ResultReader r(path);
  const std::optional<MeshTable> m = r.mesh();
  ASSERT_TRUE(m.has_value());
  const MeshTable want = make_mesh();
  EXPECT_EQ(m->triangles, want.triangles);
  EXPECT_EQ(m->point_body, want.point_body);
  EXPECT_EQ(m->point_vertex, want.point_vertex);
  expect_same_bits(m->body_points, want.body_points);
  EXPECT_EQ(m->point_cluster, want.point_cluster);
  EXPECT_EQ(m->first_point, want.first_point);
  expect_same(r.snapshot(0), s);
  expect_same(r.final_state(), fin);
  // The layout: shapes and element types as the comment in result_file.hpp says.
  const h5::File f = h5::File::open_read_only(path);
  const h5::Group g = f.root().open_group("snapshots").open_group("000000");
  EXPECT_EQ(g.open_dataset("mesh_points").dims(), (std::vector<hsize_t>{5, 3}));
  const h5::ElementType pt = g.open_dataset("mesh_points").element_type();
  EXPECT_EQ(pt.cls, H5T_FLOAT);
  EXPECT_EQ(pt.size, 4u);
  EXPECT_EQ(g.open_dataset("mesh_broken").element_type().size, 1u);
  EXPECT_EQ(g.open_dataset("fragment").element_type().size, 8u);
  EXPECT_EQ(f.root().open_group("mesh").open_dataset("triangles").dims(), (std::vector<hsize_t>{2, 3}));
}

TEST_F(ResultFileTest, StatesWithoutTheNewerDatasetsReadAsAbsent) {
  const std::string path = file("result.h5");
  {
    ResultWriter w(path);
    w.write_root(make_root("old"));
    w.write_final(make_state(3, 1, false));  // as engines before result.xdmf wrote it
    w.commit();
  }
  const ResultReader r(path);
  const Snapshot fin = r.final_state();
  EXPECT_FALSE(fin.fragment.has_value());
  EXPECT_FALSE(fin.broken.has_value());
  EXPECT_FALSE(fin.mesh.has_value());
  EXPECT_FALSE(r.mesh().has_value());
}

TEST_F(ResultFileTest, InconsistentMeshInputThrows) {
  ResultWriter w(file("result.h5"));
  Snapshot s = make_state(2, 1, false);
  s.mesh = make_mesh_state(5, 1);
  EXPECT_THROW(w.write_final(s), std::invalid_argument);  // no /mesh yet
  MeshTable bad = make_mesh();
  bad.triangles[1][2] = 5;  // point out of range
  EXPECT_THROW(w.write_mesh(bad), std::invalid_argument);
  bad = make_mesh();
  bad.point_body[3] = 0;  // point of body 1 naming body 0
  EXPECT_THROW(w.write_mesh(bad), std::invalid_argument);
  bad = make_mesh();
  bad.first_point.back() = 4;
  EXPECT_THROW(w.write_mesh(bad), std::invalid_argument);
  bad = make_mesh();
  bad.first_point = {0, 9, 5};  // past the 5 points, then back
  EXPECT_THROW(w.write_mesh(bad), std::invalid_argument);
  w.write_mesh(make_mesh());
  s.mesh = make_mesh_state(4, 1);  // 4 points, the mesh has 5
  EXPECT_THROW(w.write_final(s), std::invalid_argument);
  s.mesh = make_mesh_state(5, 1);
  s.fragment = std::vector<std::int64_t>{0};  // 1 label for 2 bodies
  EXPECT_THROW(w.write_final(s), std::invalid_argument);
  s.fragment.reset();
  w.write_final(s);
}

TEST_F(ResultFileTest, InconsistentFaceIndexThrows) {
  ResultWriter w(file("result.h5"));
  BodyTable b = make_bodies(4);
  b.shapes[1].faces[0][0] = 4;
  EXPECT_THROW(w.write_bodies(b), std::invalid_argument);
}

}  // namespace
}  // namespace tube
