// result.h5 writer and reader: every group round-trips bit for bit and a file is
// complete or absent (bad files and bad input: result_file_errors_test.cpp).
#include "result_test_util.hpp"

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

using namespace result_test;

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


// A mesh of two bodies (3 + 2 points) for the layout tests; not a real surface.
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



}  // namespace
}  // namespace tube
