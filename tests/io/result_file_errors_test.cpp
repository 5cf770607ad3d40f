// result.h5 refuses what is wrong: every kind of bad file is a std::runtime_error
// naming it, and inconsistent input to the writer throws before anything is written.
#include "result_test_util.hpp"

#include <fstream>
#include <string>

namespace tube {
namespace {

using namespace result_test;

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
