// result.xdmf from a hand-built result.h5 (engine/io/xdmf.hpp): the time steps
// are the snapshots then a later /final, the file passes the independent checker
// of tests/integration/xdmf_check.hpp, and files it cannot describe are errors.
#include "temp_dir.hpp"
#include "io/xdmf.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <random>

#include "../integration/xdmf_check.hpp"
#include "io/result_file.hpp"

namespace tube {
namespace {

namespace fs = std::filesystem;

class XdmfTest : public ::testing::Test {
 protected:
  std::string file(const std::string& name) const { return tmp_.file(name); }

  test::TempDir tmp_{"tube-xdmf-test"};
};

// Two bodies: a tetrahedron (4 points, 4 triangles) and a "sphere" of 3 points.
MeshTable mesh() {
  MeshTable m;
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}, {4, 5, 6}};
  m.point_body = {0, 0, 0, 0, 1, 1, 1};
  m.point_vertex = {0, 1, 2, 3, 0, 0, 0};
  for (int i = 0; i < 7; ++i) m.body_points.push_back(Vec3(i, 0, 0));
  m.point_cluster = {3, 3, 3, 3, -1, -1, -1};
  m.first_point = {0, 4, 7};
  return m;
}

Snapshot state(double t) {
  Snapshot s;
  s.time = t;
  s.step = static_cast<std::int64_t>(t * 1000);
  s.position = {Vec3(0, 0, t), Vec3(1, 0, t)};
  s.orientation = {Quat::Identity(), Quat::Identity()};
  s.velocity = {Vec3::Zero(), Vec3::Zero()};
  s.angular_velocity = {Vec3::Zero(), Vec3::Zero()};
  s.cluster = {3, -1};
  s.fragment = std::vector<std::int64_t>{0, 1};
  s.broken = std::vector<std::int8_t>{0, 0};
  s.mesh = Snapshot::Mesh{std::vector<float>(21, static_cast<float>(t)), std::vector<float>(21, 0.f),
                          {0, 0, 0, 0, 1, 1, 1}, {0, 0, 0, 0, 0, 0, 0}};
  return s;
}

void write(const std::string& path, const std::vector<double>& snapshot_times, double final_time,
           bool with_mesh = true) {
  ResultWriter w(path);
  RootInfo root;
  root.run_id = "x";
  root.kind = "scene";
  w.write_root(root);
  BodyTable b;
  b.mass = {1, 2};
  b.volume = {0.1, 0.2};
  b.inertia = {Vec3(1, 1, 1), Vec3(2, 2, 2)};
  b.cluster = {3, -1};
  b.shape = {0, 0};
  b.shapes.push_back({"sphere", 0.1, {Vec3::Zero()}, {}});
  w.write_bodies(b);
  if (with_mesh) w.write_mesh(mesh());
  for (std::size_t k = 0; k < snapshot_times.size(); ++k) {
    Snapshot s = state(snapshot_times[k]);
    if (!with_mesh) s.mesh.reset();
    w.write_snapshot(static_cast<int>(k), s);
  }
  Snapshot fin = state(final_time);
  if (!with_mesh) fin.mesh.reset();
  w.write_final(fin);
  w.commit();
}

TEST_F(XdmfTest, SnapshotsThenALaterFinalPassTheChecker) {
  const std::string h5 = file("result.h5"), x = file("result.xdmf");
  write(h5, {0.0, 0.1, 0.2}, 0.25);
  write_result_xdmf(h5, x);
  EXPECT_FALSE(fs::exists(x + ".tmp"));
  const xdmf_check::Report r = xdmf_check::check_file(x);
  ASSERT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections.size(), 2u);
  for (const auto& c : r.collections) {
    ASSERT_EQ(c.grids.size(), 4u) << c.name;
    EXPECT_EQ(c.grids[1].time, 0.1);  // %.17g text reads back as the same double
    EXPECT_EQ(c.grids[1].group, "/snapshots/000001");
    EXPECT_EQ(c.grids[3].group, "/final");
  }
  EXPECT_EQ(r.collections[0].name, "surface");
  EXPECT_EQ(r.collections[0].grids[0].points, 7u);
  EXPECT_EQ(r.collections[0].grids[0].cells, 5u);
  EXPECT_EQ(r.collections[1].name, "centres");
  EXPECT_EQ(r.collections[1].grids[0].points, 2u);
  const std::string text = result_xdmf(h5, "renamed.h5");
  EXPECT_NE(text.find(">renamed.h5:/mesh/triangles</DataItem>"), std::string::npos);
  EXPECT_EQ(text.find("result.h5"), std::string::npos);
}

TEST_F(XdmfTest, AFinalStateAtTheLastSnapshotsTimeIsNotRepeated) {
  const std::string h5 = file("result.h5"), x = file("result.xdmf");
  write(h5, {0.0, 0.1}, 0.1);
  write_result_xdmf(h5, x);
  const xdmf_check::Report r = xdmf_check::check_file(x);
  ASSERT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections[0].grids.size(), 2u);
  EXPECT_EQ(r.collections[0].grids[1].group, "/snapshots/000001");
}

TEST_F(XdmfTest, WithoutSnapshotsTheFinalStateIsTheOneStep) {
  const std::string h5 = file("result.h5"), x = file("result.xdmf");
  write(h5, {}, 0.5);
  write_result_xdmf(h5, x);
  const xdmf_check::Report r = xdmf_check::check_file(x);
  ASSERT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections[0].grids.size(), 1u);
  EXPECT_EQ(r.collections[0].grids[0].time, 0.5);
}

TEST_F(XdmfTest, WithoutTheMeshOnlyTheCentresAreShown) {
  const std::string h5 = file("result.h5"), x = file("result.xdmf");
  write(h5, {0.0, 0.1}, 0.2, /*with_mesh=*/false);  // output.mesh = false
  write_result_xdmf(h5, x);
  const xdmf_check::Report r = xdmf_check::check_file(x);
  ASSERT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections.size(), 1u);
  EXPECT_EQ(r.collections[0].name, "centres");
  EXPECT_EQ(r.collections[0].grids.size(), 3u);
}

TEST_F(XdmfTest, FilesItCannotDescribeAreErrors) {
  const std::string h5 = file("result.h5");
  {
    ResultWriter w(h5);  // no /bodies: as no engine writes it, or one older than result.xdmf
    RootInfo root;
    root.kind = "scene";
    w.write_root(root);
    Snapshot fin = state(0.1);
    fin.mesh.reset();
    w.write_final(fin);
    w.commit();
  }
  try {
    result_xdmf(h5, "result.h5");
    ADD_FAILURE() << "no error for a file without /bodies/index";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/bodies/index"), std::string::npos) << e.what();
  }
  write(h5, {0.2, 0.1}, 0.3);  // snapshot times out of order
  EXPECT_THROW(result_xdmf(h5, "result.h5"), std::runtime_error);
  write(h5, {0.0}, 0.1);
  EXPECT_THROW(result_xdmf(h5, "dir/result.h5"), std::invalid_argument);
  EXPECT_THROW(result_xdmf(h5, ""), std::invalid_argument);
  EXPECT_THROW(result_xdmf(file("missing.h5"), "missing.h5"), std::runtime_error);
  // A failed write leaves neither the file nor its .tmp.
  EXPECT_THROW(write_result_xdmf(file("missing.h5"), file("out.xdmf")), std::runtime_error);
  EXPECT_FALSE(fs::exists(file("out.xdmf")));
  EXPECT_FALSE(fs::exists(file("out.xdmf.tmp")));
}

}  // namespace
}  // namespace tube
