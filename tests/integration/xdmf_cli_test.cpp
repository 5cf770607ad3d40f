// result.xdmf through the real `dem` binary: every kind of run leaves one next to
// result.h5, and an independent checker (xdmf_check.hpp: strict XML, every
// DataItem against its HDF5 dataset) passes it; the mesh points are the bodies'
// faces where the recorded state puts them, moving with their rigid-body
// velocities, and the fragments are those of the radial test (4 x 3 sectors).
#include <gtest/gtest.h>
#include <hdf5.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>

#include "cli_util.hpp"
#include "xdmf_check.hpp"

namespace tube::cli_test {
namespace {

using xdmf_check::Collection;
using xdmf_check::Report;

// Whole datasets read with the C API, converted to T.
template <class T>
std::vector<T> read(hid_t file, const std::string& path, hid_t mem_type, std::vector<hsize_t>* dims = nullptr) {
  const hid_t ds = H5Dopen2(file, path.c_str(), H5P_DEFAULT);
  EXPECT_GE(ds, 0) << path;
  if (ds < 0) return {};
  const hid_t space = H5Dget_space(ds);
  std::vector<hsize_t> d(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  H5Sget_simple_extent_dims(space, d.data(), nullptr);
  std::size_t n = 1;
  for (hsize_t k : d) n *= k;
  std::vector<T> v(n);
  if (n > 0) {
    EXPECT_GE(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()), 0) << path;
  }
  H5Sclose(space);
  H5Dclose(ds);
  if (dims) *dims = d;
  return v;
}
std::vector<double> doubles(hid_t f, const std::string& p, std::vector<hsize_t>* d = nullptr) {
  return read<double>(f, p, H5T_NATIVE_DOUBLE, d);
}
std::vector<long long> ints(hid_t f, const std::string& p, std::vector<hsize_t>* d = nullptr) {
  return read<long long>(f, p, H5T_NATIVE_LLONG, d);
}

const Collection* find(const Report& r, const std::string& name) {
  for (const Collection& c : r.collections)
    if (c.name == name) return &c;
  return nullptr;
}

// The checker passes, and the two series hold the expected fields and steps.
Report expect_valid(const fs::path& xdmf, std::size_t steps, std::size_t bodies) {
  const Report r = xdmf_check::check_file(xdmf);
  EXPECT_TRUE(r.problems.empty()) << xdmf << ":\n" << r.describe();
  const Collection* surface = find(r, "surface");
  const Collection* centres = find(r, "centres");
  EXPECT_TRUE(surface && centres) << "the surface and centres series";
  if (!surface || !centres) return r;
  EXPECT_EQ(surface->grids.size(), steps);
  EXPECT_EQ(centres->grids.size(), steps);
  for (std::size_t k = 0; k < std::min(surface->grids.size(), centres->grids.size()); ++k) {
    const auto& s = surface->grids[k];
    const auto& c = centres->grids[k];
    EXPECT_EQ(s.time, c.time);
    EXPECT_EQ(s.topology, "Triangle");
    EXPECT_EQ(c.topology, "Polyvertex");
    EXPECT_EQ(c.points, bodies);
    EXPECT_EQ(c.cells, bodies);
    EXPECT_GT(s.cells, 0u);
    for (const char* a : {"body", "cluster", "fragment", "broken", "velocity"}) EXPECT_TRUE(s.attributes.count(a)) << a;
    for (const char* a : {"cluster", "fragment", "broken", "velocity", "angular_velocity", "mass", "volume"})
      EXPECT_TRUE(c.attributes.count(a)) << a;
  }
  return r;
}

// The faces of shape k of the file: vertex lists, and the shape's vertices and r.
struct FileShape {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<long long>> faces;
  double radius = 0;
};
FileShape file_shape(hid_t f, long long k) {
  FileShape s;
  const std::string g = "/bodies/shapes/" + std::to_string(k);
  const std::vector<double> v = doubles(f, g + "/vertices");
  for (std::size_t i = 0; i + 2 < v.size(); i += 3) s.vertices.emplace_back(v[i], v[i + 1], v[i + 2]);
  const std::vector<long long> idx = ints(f, g + "/faces"), off = ints(f, g + "/face_offsets");
  for (std::size_t j = 0; j + 1 < off.size(); ++j) s.faces.emplace_back(idx.begin() + off[j], idx.begin() + off[j + 1]);
  const hid_t a = H5Aopen_by_name(f, g.c_str(), "radius", H5P_DEFAULT, H5P_DEFAULT);
  H5Aread(a, H5T_NATIVE_DOUBLE, &s.radius);
  H5Aclose(a);
  return s;
}

// /mesh against the recorded state: for every point of the first grid's state,
// mesh_points = x + R(q) p and mesh_velocity = v + w x (R p), p = /mesh/body_points
// (float32: 1e-6 relative); and every drawn face lies on its core face's plane
// pushed out by the rounding radius (polyhedra; spheres: on the sphere).
void expect_mesh_follows_state(const fs::path& h5, const std::string& group) {
  const hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0) << h5;
  const std::vector<double> x = doubles(f, group + "/position"), q = doubles(f, group + "/orientation");
  const std::vector<double> v = doubles(f, group + "/velocity"), w = doubles(f, group + "/angular_velocity");
  const std::vector<double> bp = doubles(f, "/mesh/body_points");
  const std::vector<long long> pb = ints(f, "/mesh/point_body"), pv = ints(f, "/mesh/point_vertex");
  const std::vector<long long> shape = ints(f, "/bodies/shape");
  const std::vector<double> mp = doubles(f, group + "/mesh_points"), mv = doubles(f, group + "/mesh_velocity");
  ASSERT_EQ(mp.size(), bp.size());
  ASSERT_EQ(mv.size(), bp.size());
  ASSERT_EQ(pb.size() * 3, bp.size());
  std::set<long long> seen_bodies;
  for (std::size_t i = 0; i < pb.size(); ++i) {
    const auto b = static_cast<std::size_t>(pb[i]);
    seen_bodies.insert(pb[i]);
    const Eigen::Quaterniond rot(q[4 * b], q[4 * b + 1], q[4 * b + 2], q[4 * b + 3]);  // w, x, y, z
    const Eigen::Vector3d p(bp[3 * i], bp[3 * i + 1], bp[3 * i + 2]);
    const Eigen::Vector3d arm = rot * p;
    const Eigen::Vector3d want_x = Eigen::Vector3d(x[3 * b], x[3 * b + 1], x[3 * b + 2]) + arm;
    const Eigen::Vector3d want_v =
        Eigen::Vector3d(v[3 * b], v[3 * b + 1], v[3 * b + 2]) + Eigen::Vector3d(w[3 * b], w[3 * b + 1], w[3 * b + 2]).cross(arm);
    for (int c = 0; c < 3; ++c) {
      ASSERT_NEAR(mp[3 * i + c], want_x[c], 1e-6 * want_x.norm() + 1e-9) << "point " << i << " of body " << b;
      ASSERT_NEAR(mv[3 * i + c], want_v[c], 1e-6 * want_v.norm() + 1e-9) << "point " << i << " of body " << b;
    }
  }
  EXPECT_EQ(seen_bodies.size(), shape.size()) << "every body is drawn";
  // The drawn shape against the file's shapes.
  for (std::size_t i = 0; i < pb.size();) {
    const auto b = static_cast<std::size_t>(pb[i]);
    const FileShape s = file_shape(f, shape[b]);
    std::size_t end = i;
    while (end < pb.size() && pb[end] == pb[i]) ++end;
    auto point = [&](std::size_t k) { return Eigen::Vector3d(bp[3 * k], bp[3 * k + 1], bp[3 * k + 2]); };
    if (s.faces.empty()) {
      for (std::size_t k = i; k < end; ++k)
        EXPECT_NEAR((point(k) - s.vertices[static_cast<std::size_t>(pv[k])]).norm(), s.radius, 1e-12);
    } else {
      EXPECT_EQ(end - i, s.vertices.size());
      for (const auto& face : s.faces) {
        // Newell's normal of the core face.
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        for (std::size_t k = 0; k < face.size(); ++k)
          n += s.vertices[face[k]].cross(s.vertices[face[(k + 1) % face.size()]]);
        n.normalize();
        for (const long long vi : face) {
          const std::size_t k = i + static_cast<std::size_t>(vi);
          EXPECT_EQ(pv[k], vi);
          EXPECT_NEAR(n.dot(point(k) - s.vertices[vi]), s.radius, 1e-9 * s.radius) << "body " << b;
        }
      }
    }
    i = end;
  }
  H5Fclose(f);
}

fs::path run_ok(const TempDir& dir, const std::string& name, const nlohmann::json& spec) {
  const fs::path p = write_spec(dir, name + ".json", spec);
  const CliResult r = run_dem({"run", p.string(), "--out", (dir / name).string(), "--threads", "1"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  return dir / name;
}

std::size_t snapshot_count(const fs::path& h5) {
  const hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  hsize_t n = 0;
  if (H5Lexists(f, "/snapshots", H5P_DEFAULT) > 0) {
    const hid_t g = H5Gopen2(f, "/snapshots", H5P_DEFAULT);
    H5Gget_num_objs(g, &n);
    H5Gclose(g);
  }
  H5Fclose(f);
  return static_cast<std::size_t>(n);
}

TEST(Xdmf, RadialRunIsATimeSeriesOfTheBreakingShell) {
  TempDir dir;
  const fs::path out = run_ok(dir, "radial", {{"kind", "radial"}, {"output", {{"snapshot_every", 0.005}}}});
  const fs::path h5 = out / "result.h5", xdmf = out / "result.xdmf";
  ASSERT_TRUE(fs::exists(xdmf));
  EXPECT_FALSE(fs::exists(out / "result.xdmf.tmp"));
  const std::size_t snaps = snapshot_count(h5);
  ASSERT_GT(snaps, 5u);
  // The snapshots, then /final (the run ends between two snapshots).
  const Report r = expect_valid(xdmf, snaps + 1, 12);
  const Collection* surface = find(r, "surface");
  ASSERT_TRUE(surface);
  EXPECT_EQ(surface->grids.front().group, "/snapshots/000000");
  EXPECT_EQ(surface->grids.back().group, "/final");
  EXPECT_EQ(surface->grids.front().points, 12u * 8u);  // 8 drawn vertices per sector
  EXPECT_EQ(surface->grids.front().cells, 12u * 12u);  // 6 quads per sector
  EXPECT_EQ(read_text(xdmf).find(out.string()), std::string::npos) << "an absolute path in the XDMF";
  expect_mesh_follows_state(h5, "/snapshots/000000");
  expect_mesh_follows_state(h5, "/final");

  // Fragments: one shell at the start, four fragments of three sectors at the
  // end, every sector of the broken shell flagged; per point as per body.
  const hid_t f = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_EQ(ints(f, "/snapshots/000000/fragment"), std::vector<long long>(12, 0));
  EXPECT_EQ(ints(f, "/snapshots/000000/broken"), std::vector<long long>(12, 0));
  const std::vector<long long> frag = ints(f, "/final/fragment");
  ASSERT_EQ(frag.size(), 12u);
  std::vector<int> sizes(12, 0);
  for (const long long l : frag) ++sizes.at(static_cast<std::size_t>(l));
  EXPECT_EQ(std::vector<int>(sizes.begin(), sizes.begin() + 4), std::vector<int>(4, 3));
  EXPECT_EQ(*std::max_element(frag.begin(), frag.end()), 3);
  EXPECT_EQ(frag.front(), 0);
  for (std::size_t b = 1; b < 12; ++b) {
    EXPECT_LE(frag[b], *std::max_element(frag.begin(), frag.begin() + b) + 1);  // first-seen order
  }
  EXPECT_EQ(ints(f, "/final/broken"), std::vector<long long>(12, 1));
  const std::vector<long long> pb = ints(f, "/mesh/point_body"), pf = ints(f, "/final/mesh_fragment");
  ASSERT_EQ(pf.size(), pb.size());
  for (std::size_t i = 0; i < pb.size(); ++i) ASSERT_EQ(pf[i], frag[static_cast<std::size_t>(pb[i])]);
  H5Fclose(f);

  // The pair moves together: the references are relative.
  const fs::path moved = dir / "moved";
  fs::create_directories(moved);
  fs::copy_file(h5, moved / "result.h5");
  fs::copy_file(xdmf, moved / "result.xdmf");
  fs::remove_all(out);
  EXPECT_TRUE(xdmf_check::check_file(moved / "result.xdmf").problems.empty());
}

TEST(Xdmf, SceneWithoutSnapshotsHasItsFinalStateAsOneStep) {
  TempDir dir;
  // Two spheres (icosahedra) ...
  nlohmann::json spheres = nlohmann::json::parse(read_text(example_spec("scene_two_spheres.json")));
  fs::path out = run_ok(dir, "spheres", spheres);
  Report r = expect_valid(out / "result.xdmf", 1, 2);
  ASSERT_TRUE(find(r, "surface"));
  EXPECT_EQ(find(r, "surface")->grids[0].group, "/final");
  EXPECT_EQ(find(r, "surface")->grids[0].points, 2u * 12u);
  expect_mesh_follows_state(out / "result.h5", "/final");
  // ... and a rotated box and tetrahedron.
  out = run_ok(dir, "redraw", nlohmann::json::parse(read_text(test_spec("run_redraw.json"))));
  r = expect_valid(out / "result.xdmf", 1, 2);
  ASSERT_TRUE(find(r, "surface"));
  EXPECT_EQ(find(r, "surface")->grids[0].points, 8u + 4u);
  expect_mesh_follows_state(out / "result.h5", "/final");
}

TEST(Xdmf, WithoutTheMeshTheCentresRemain) {
  TempDir dir;
  nlohmann::json spec = nlohmann::json::parse(read_text(example_spec("scene_two_spheres.json")));
  spec["output"]["mesh"] = false;
  spec["output"]["snapshot_every"] = 0.004;
  const fs::path out = run_ok(dir, "spheres", spec);
  const Report r = xdmf_check::check_file(out / "result.xdmf");
  EXPECT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections.size(), 1u);
  EXPECT_EQ(r.collections[0].name, "centres");
  EXPECT_EQ(r.collections[0].grids.size(), 3u + 1u);  // t = 0, 0.004, 0.008, then /final (0.01)
  const hid_t f = H5Fopen((out / "result.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_EQ(H5Lexists(f, "/mesh", H5P_DEFAULT), 0);
  EXPECT_EQ(H5Lexists(f, "/final/mesh_points", H5P_DEFAULT), 0);
  EXPECT_GT(H5Lexists(f, "/final/fragment", H5P_DEFAULT), 0);  // fragments do not need the mesh
  H5Fclose(f);
}

// The checker can fail: each defect planted in a good file is reported.
TEST(Xdmf, CheckerReportsEveryPlantedDefect) {
  TempDir dir;
  const fs::path out = run_ok(dir, "spheres", nlohmann::json::parse(read_text(example_spec("scene_two_spheres.json"))));
  const fs::path xdmf = out / "result.xdmf";
  const std::string good = read_text(xdmf);
  ASSERT_TRUE(xdmf_check::check_text(xdmf, good).problems.empty());
  auto replaced = [&](const std::string& from, const std::string& to) {
    const std::size_t at = good.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    std::string s = good;
    return at == std::string::npos ? s : s.replace(at, from.size(), to);
  };
  const std::vector<std::pair<std::string, std::string>> defects = {
      {"Dimensions=\"24 3\"", "Dimensions=\"23 3\""},             // shape
      {"NumberType=\"Float\" Precision=\"4\"", "NumberType=\"Float\" Precision=\"8\""},  // type
      {"/final/mesh_points", "/final/mesh_pointz"},               // missing dataset
      {">result.h5:", ">/tmp/result.h5:"},                         // absolute file
      {">result.h5:", ">other.h5:"},                               // missing file
      {"</Topology>", "</Topologie>"},                             // XML
      {"Center=\"Node\"", "Center=\"Cell\""},                      // centring
      {"CollectionType=\"Temporal\"", "CollectionType=\"Spatial\""},
      {"<Time Value=\"", "<Time Value=\"1"},                       // time differs from the group's
      {"TopologyType=\"Triangle\" NumberOfElements=\"40\"", "TopologyType=\"Triangle\" NumberOfElements=\"41\""},
      {"/mesh/triangles", "/mesh/point_body"},                     // connectivity of the wrong shape
      {"<Xdmf Version=\"3.0\">", "<Xdmf Version=\"3.0\" Version=\"2.0\">"},
      {"<?xml", "<!DOCTYPE x [<!ENTITY a \"b\">]><?xml"},
  };
  for (const auto& [from, to] : defects) {
    EXPECT_FALSE(xdmf_check::check_text(xdmf, replaced(from, to)).problems.empty()) << from << " -> " << to;
  }
  // Connectivity out of range: the triangles of 24 points in a grid of 12.
  EXPECT_FALSE(xdmf_check::check_text(xdmf, replaced("Dimensions=\"24 3\" NumberType=\"Float\" Precision=\"4\" Format=\"HDF\">result.h5:/final/mesh_points",
                                                     "Dimensions=\"2 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">result.h5:/final/position"))
                   .problems.empty());
}

}  // namespace
}  // namespace tube::cli_test
