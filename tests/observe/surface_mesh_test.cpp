// The drawn surface of the bodies (observe/surface_mesh.hpp): face planes pushed
// out by exactly the rounding radius, so a box is drawn at its outer size and the
// sectors of a shell meet on their cut planes; outward triangles; spheres as
// icosahedra on the sphere; points and velocities placed as a rigid body moves.
#include "observe/surface_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace tube {
namespace {

// n_f . (p_v - v) = r for every face f and each of its vertices v: each drawn
// face lies on its core face's plane pushed out by r.
void expect_faces_pushed_out_by_r(const Shape& s, const ShapeSurface& d, double tol) {
  ASSERT_EQ(d.points.size(), s.vertices.size());
  for (std::size_t f = 0; f < s.faces.size(); ++f) {
    for (const int v : s.faces[f]) {
      EXPECT_NEAR(s.face_normals[f].dot(d.points[v] - s.vertices[v]), s.radius, tol)
          << s.kind << " face " << f << " vertex " << v;
    }
  }
}

// Every triangle faces away from the shape's centre (convex: the origin, the
// centre of mass, is inside), and no triangle is degenerate.
void expect_outward(const std::vector<Vec3>& p, const std::vector<std::array<std::int32_t, 3>>& tris,
                    const Vec3& centre) {
  for (const auto& t : tris) {
    const Vec3 n = (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]);
    EXPECT_GT(n.norm(), 0.0);
    EXPECT_GT(n.dot((p[t[0]] + p[t[1]] + p[t[2]]) / 3 - centre), 0.0);
  }
}

TEST(SurfaceMesh, BoxIsDrawnAtItsOuterSize) {
  const Vec3 size(0.02, 0.01, 0.04);  // m, rounding included
  const Shape box = make_box(size, 0.002);
  const ShapeSurface d = shape_surface(box);
  expect_faces_pushed_out_by_r(box, d, 1e-15);
  // Whatever the principal axes' order, each corner is half a diagonal away.
  for (const Vec3& p : d.points) EXPECT_NEAR(p.norm(), 0.5 * size.norm(), 1e-15);
  EXPECT_EQ(d.triangles.size(), 12u);  // 6 quads, 2 triangles each
  expect_outward(d.points, d.triangles, Vec3::Zero());
}

TEST(SurfaceMesh, ShellSectorsMeetOnTheirCutPlanes) {
  const ShellGeometry g;  // the paper's shell: 12 sectors, r = 0.5 mm
  const Shape s = make_shell_sector(g);
  const ShapeSurface d = shape_surface(s);
  expect_faces_pushed_out_by_r(s, d, 1e-15);
  expect_outward(d.points, d.triangles, Vec3::Zero());
  // Back in the sector's local frame (the sector spans -pi/12..pi/12 about +x, axis
  // z): the drawn cut faces lie on the radial cut planes themselves, so the next
  // sector's drawn face is the same plane; the end caps at z = +-L/2.
  const double half = std::numbers::pi / g.sectors;
  const Vec3 cut_plus(-std::sin(half), std::cos(half), 0), cut_minus(std::sin(half), std::cos(half), 0);
  auto local = [&](const Vec3& p) { return Vec3(s.local_to_body.conjugate() * p + s.centroid_local); };
  for (int v : {1, 5, 6, 2}) EXPECT_NEAR(cut_plus.dot(local(d.points[v])), 0.0, 1e-15) << v;
  for (int v : {0, 3, 7, 4}) EXPECT_NEAR(cut_minus.dot(local(d.points[v])), 0.0, 1e-15) << v;
  for (int v = 0; v < 8; ++v) EXPECT_NEAR(std::abs(local(d.points[v]).z()), 0.5 * g.length, 1e-15) << v;
}

TEST(SurfaceMesh, SphereIsAnIcosahedronOnTheSphere) {
  const Shape ball = make_sphere(0.003);
  const ShapeSurface d = shape_surface(ball);
  ASSERT_EQ(d.points.size(), 12u);
  EXPECT_EQ(d.triangles.size(), 20u);
  for (const Vec3& p : d.points) EXPECT_NEAR(p.norm(), 0.003, 1e-15);
  for (const std::int32_t v : d.point_vertex) EXPECT_EQ(v, 0);
  expect_outward(d.points, d.triangles, Vec3::Zero());
}

TEST(SurfaceMesh, SharpCornersAreCapped) {
  // A needle: the apex's three faces meet far out once pushed by r; capped.
  const double r = 1e-3;
  const Shape needle = make_convex_polyhedron(
      {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0, 0.01, 0), Vec3(0.001, 0.001, 0.2)},
      {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {2, 0, 3}}, r);
  const ShapeSurface d = shape_surface(needle);
  double longest = 0;
  for (std::size_t v = 0; v < d.points.size(); ++v)
    longest = std::max(longest, (d.points[v] - needle.vertices[v]).norm());
  EXPECT_NEAR(longest, kMaxInflation * r, 1e-12);  // the apex hits the cap
}

TEST(SurfaceMesh, BodiesOwnTheirPoints) {
  const std::vector<Shape> shapes = {make_shell_sector(ShellGeometry{}), make_sphere(0.002)};
  const std::vector<int> body_shape = {0, 1, 0};
  const SurfaceMesh m = build_surface_mesh(shapes, body_shape);
  EXPECT_EQ(m.first_point, (std::vector<std::int32_t>{0, 8, 20, 28}));
  ASSERT_EQ(m.point_body.size(), 28u);
  EXPECT_EQ(m.point_body[7], 0);
  EXPECT_EQ(m.point_body[8], 1);
  EXPECT_EQ(m.point_body[27], 2);
  EXPECT_EQ(m.triangles.size(), 12u + 20u + 12u);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const std::int32_t body = m.point_body[m.triangles[t][0]];
    for (const std::int32_t i : m.triangles[t]) {
      EXPECT_EQ(m.point_body[i], body) << "triangle " << t << " spans two bodies";
    }
  }
  EXPECT_THROW(build_surface_mesh(shapes, std::vector<int>{0, 2}), std::invalid_argument);
}

TEST(SurfaceMesh, PointsMoveAndTurnWithTheirBody) {
  const std::vector<Shape> shapes = {make_box(Vec3(0.02, 0.01, 0.04), 0.002)};
  const std::vector<int> body_shape = {0, 0};
  const SurfaceMesh m = build_surface_mesh(shapes, body_shape);
  const std::vector<Vec3> x = {Vec3(1, 2, 3), Vec3(-0.5, 0, 0.25)};  // m
  const std::vector<Quat> q = {Quat(Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitZ())),
                               Quat::Identity()};
  const std::vector<Vec3> v = {Vec3(0.1, 0, 0), Vec3::Zero()};    // m/s
  const std::vector<Vec3> w = {Vec3(0, 0, 10), Vec3(0, 0, 0)};    // rad/s
  std::vector<float> points, velocity;
  place_surface_points(m, x, q, v, w, &points, &velocity);
  ASSERT_EQ(points.size(), 3 * m.body_points.size());
  for (std::size_t i = 0; i < m.body_points.size(); ++i) {
    const std::size_t b = static_cast<std::size_t>(m.point_body[i]);
    const Vec3 p = m.body_points[i];
    // A quarter turn about z: (px, py, pz) -> (-py, px, pz).
    const Vec3 arm = b == 0 ? Vec3(-p.y(), p.x(), p.z()) : p;
    const Vec3 want_x = x[b] + arm;
    const Vec3 want_v = v[b] + w[b].cross(arm);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(points[3 * i + c], want_x[c], 1e-6 * std::abs(want_x[c]) + 1e-9) << i;
      EXPECT_NEAR(velocity[3 * i + c], want_v[c], 1e-6) << i;
    }
  }
  EXPECT_THROW(place_surface_points(m, {x.data(), 1}, q, v, w, &points, &velocity), std::invalid_argument);
}

}  // namespace
}  // namespace tube
