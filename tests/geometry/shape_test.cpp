// Tests of the spheropolyhedral shapes and their exact mass properties
// (engine/geometry/shape.hpp, DESIGN.md section 2). Every value is checked against
// an analytic or independently computed reference with a stated tolerance:
//  * Steiner formula V = V_core + S r + M r^2 + 4/3 pi r^3, with V_core, S and M
//    computed here by other means (divergence theorem, acos of normals);
//  * the rounded box decomposed by hand into axis-aligned pieces (exact);
//  * a deterministic 3-D midpoint-rule grid quadrature of the signed-distance
//    field (smoothed indicator, O(h^2)), accurate to ~1e-4, checked at 0.1 %.

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry/shape.hpp"
#include "shape_test_util.hpp"

namespace tube {
namespace {

using namespace shape_test;

// ---------- Test polyhedra ---------------------------------------------------------
struct Poly {
  std::vector<Vec3> v;
  Faces f;
};

Poly cube(double a = 1.0) {  // [-a/2, a/2]^3, index = bx + 2 by + 4 bz
  Poly p;
  for (int i = 0; i < 8; ++i)
    p.v.push_back(0.5 * a * Vec3((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1));
  p.f = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  return p;
}

Poly regular_tetrahedron() {
  Poly p;
  p.v = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  p.f = orient_outward(p.v, {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}});
  return p;
}

Poly irregular_tetrahedron() {
  Poly p;
  p.v = {{0.1, -0.2, 0.05}, {1.3, 0.1, -0.1}, {0.2, 0.9, 0.3}, {0.4, 0.3, 1.1}};
  p.f = orient_outward(p.v, {{0, 1, 2}, {0, 1, 3}, {0, 2, 3}, {1, 2, 3}});
  return p;
}

Poly octahedron() {
  Poly p;
  p.v = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  Faces f;
  for (int sx = 0; sx < 2; ++sx)
    for (int sy = 0; sy < 2; ++sy)
      for (int sz = 0; sz < 2; ++sz) f.push_back({sx, 2 + sy, 4 + sz});
  p.f = orient_outward(p.v, f);
  return p;
}

// An affine image of a cube (a skewed parallelepiped): planar faces, convex.
Poly parallelepiped() {
  Poly p = cube();
  Mat3 a;
  a << 1.2, 0.3, -0.1, 0.05, 0.8, 0.25, 0.1, -0.2, 0.6;
  EXPECT_GT(a.determinant(), 0);  // keeps the face orientation
  for (Vec3& x : p.v) x = a * x + Vec3(0.3, -0.1, 0.2);
  return p;
}

// Truncated pyramid over an irregular pentagon, apex off-centre: pentagonal end
// faces and quadrilateral sides (planar by construction: top = apex + t (base - apex)).
Poly pentagonal_frustum() {
  Poly p;
  const std::array<Vec3, 5> base = {Vec3(1.0, 0.0, 0), Vec3(0.4, 0.9, 0), Vec3(-0.7, 0.6, 0),
                                    Vec3(-0.8, -0.5, 0), Vec3(0.3, -1.0, 0)};
  const Vec3 apex(0.25, 0.15, 1.7);
  const double t = 0.45;
  for (const Vec3& b : base) p.v.push_back(b);
  for (const Vec3& b : base) p.v.push_back(apex + t * (b - apex));
  Faces f = {{0, 1, 2, 3, 4}, {5, 6, 7, 8, 9}};
  for (int k = 0; k < 5; ++k) f.push_back({k, (k + 1) % 5, 5 + (k + 1) % 5, 5 + k});
  p.f = orient_outward(p.v, f);
  return p;
}

std::vector<std::pair<std::string, Poly>> all_polyhedra() {
  return {{"cube", cube()},
          {"regular tetrahedron", regular_tetrahedron()},
          {"irregular tetrahedron", irregular_tetrahedron()},
          {"octahedron", octahedron()},
          {"parallelepiped", parallelepiped()},
          {"pentagonal frustum", pentagonal_frustum()}};
}

// ================================ Sphere ==========================================

TEST(Sphere, VolumeAndInertiaExact) {
  const double R = 0.37e-3;
  const Shape s = make_sphere(R);
  const double v = 4.0 / 3.0 * kPi * R * R * R;
  EXPECT_EQ(s.kind, "sphere");
  EXPECT_EQ(s.radius, R);
  ASSERT_EQ(s.vertices.size(), 1u);
  EXPECT_EQ(s.vertices[0], Vec3::Zero());
  EXPECT_TRUE(s.edges.empty());
  EXPECT_TRUE(s.faces.empty());
  EXPECT_LT(rel(s.volume, v), 1e-15);
  for (int k = 0; k < 3; ++k) EXPECT_LT(rel(s.principal_inertia[k], 0.4 * R * R * v), 1e-15);
  EXPECT_EQ(s.bounding_radius, R);
  // The generic routine handles the lone-vertex case the same way.
  const MassProperties mp = swept_mass_properties({Vec3(1, 2, 3)}, {}, R);
  EXPECT_LT(rel(mp.volume, v), 1e-15);
  EXPECT_LT((mp.centroid - Vec3(1, 2, 3)).norm(), 1e-15);
  EXPECT_LT(rel(mp.inertia(1, 1), 0.4 * R * R * v), 1e-15);
  expect_invalid([] { make_sphere(0); }, "radius");
  expect_invalid([] { make_sphere(-1); }, "radius");
}

// ================================ Rounded box =====================================

// Exact mass properties of the rounded box, from its hand decomposition into
// axis-aligned pieces: core, 6 slabs, 12 quarter cylinders, 8 eighth balls.
// Returns the second moments int x^2, int y^2, int z^2 (centred, symmetric shape).
Vec3 rounded_box_second_moments(const Vec3& core, double r) {
  const double pi = kPi;
  auto sxx = [&](double a, double b, double c) {  // int x^2 with x along the side a
    double s = a * a * a * b * c / 12.0;                                    // core
    s += 2.0 * b * c * (std::pow(a / 2 + r, 3) - std::pow(a / 2, 3)) / 3.0;  // x slabs
    s += 2.0 * r * c * a * a * a / 12.0 + 2.0 * r * b * a * a * a / 12.0;   // y, z slabs
    s += 4.0 * (pi * r * r / 4.0) * a * a * a / 12.0;                       // edges along x
    // Edges along y (length b) and z (length c): quarter discs centred at x = +-a/2.
    const double quarter = (a / 2) * (a / 2) * pi * r * r / 4.0 + a * r * r * r / 3.0 +
                           pi * r * r * r * r / 16.0;
    s += 4.0 * (b + c) * quarter;
    // Vertices: 8 eighth balls centred at x = +-a/2.
    s += 8.0 * ((a / 2) * (a / 2) * pi * r * r * r / 6.0 + a * pi * r * r * r * r / 16.0 +
                pi * std::pow(r, 5) / 30.0);
    return s;
  };
  return Vec3(sxx(core.x(), core.y(), core.z()), sxx(core.y(), core.z(), core.x()),
              sxx(core.z(), core.x(), core.y()));
}

TEST(Box, SteinerVolumeAndExactInertia) {
  const Vec3 size(0.03, 0.02, 0.015);
  const double r = 0.0025;
  const Shape s = make_box(size, r);
  const Vec3 c = size - Vec3::Constant(2 * r);
  const double a = c.x(), b = c.y(), cc = c.z();
  const double steiner = a * b * cc + 2 * (a * b + b * cc + cc * a) * r +
                         kPi * (a + b + cc) * r * r + 4.0 / 3.0 * kPi * r * r * r;
  EXPECT_EQ(s.kind, "box");
  EXPECT_EQ(s.vertices.size(), 8u);
  EXPECT_EQ(s.edges.size(), 12u);
  EXPECT_EQ(s.faces.size(), 6u);
  EXPECT_LT(rel(s.volume, steiner), 1e-10);
  // Symmetric shape: the input axes are kept, centroid at the origin.
  EXPECT_TRUE(s.local_to_body.isApprox(Quat::Identity(), 1e-15));
  EXPECT_LT(s.centroid_local.norm(), 1e-15 * size.norm());
  const Vec3 m2 = rounded_box_second_moments(c, r);
  const Vec3 inertia(m2.y() + m2.z(), m2.z() + m2.x(), m2.x() + m2.y());
  for (int k = 0; k < 3; ++k) EXPECT_LT(rel(s.principal_inertia[k], inertia[k]), 1e-10) << k;
  EXPECT_LT(rel(s.bounding_radius, (0.5 * c).norm() + r), 1e-14);
  // Face normals are the axes.
  EXPECT_LT((s.face_normals[0] - Vec3(-1, 0, 0)).norm(), 1e-15);
  EXPECT_LT((s.face_normals[5] - Vec3(0, 0, 1)).norm(), 1e-15);
}

TEST(Box, TinyRoundingGivesPlainBox) {
  const Vec3 size(3.0, 2.0, 1.5);
  const double r = 1e-9;
  const Shape s = make_box(size, r);
  const double m = size.prod();
  // The rounding changes the values by O(r / size) ~ 1e-9.
  EXPECT_LT(rel(s.volume, m), 1e-8);
  EXPECT_LT(rel(s.principal_inertia.x(), m * (4.0 + 2.25) / 12.0), 1e-8);
  EXPECT_LT(rel(s.principal_inertia.y(), m * (9.0 + 2.25) / 12.0), 1e-8);
  EXPECT_LT(rel(s.principal_inertia.z(), m * (9.0 + 4.0) / 12.0), 1e-8);
}

TEST(Box, GridQuadratureAgrees) {
  const Vec3 size(0.03, 0.02, 0.015);
  const double r = 0.0025;
  const Shape s = make_box(size, r);
  const Vec3 hc = 0.5 * size - Vec3::Constant(r);
  // Closed-form signed distance of the rounded box (independent of the polyhedron code).
  auto sd = [&](const Vec3& p) {
    const Vec3 q = p.cwiseAbs() - hc;
    const double outside = q.cwiseMax(0.0).norm();
    return (outside > 0 ? outside : q.maxCoeff()) - r;
  };
  const double h = size.x() / 300;
  const GridMoments g = grid_moments(sd, -0.5 * size - Vec3::Constant(2 * h),
                                     0.5 * size + Vec3::Constant(2 * h), h);
  EXPECT_LT(rel(g.volume, s.volume), 1e-3);
  for (int k = 0; k < 3; ++k) EXPECT_LT(rel(g.inertia(k, k), s.principal_inertia[k]), 1e-3) << k;
  std::printf("  box grid: volume rel err %.2e, moments %.2e %.2e %.2e\n", rel(g.volume, s.volume),
              rel(g.inertia(0, 0), s.principal_inertia[0]),
              rel(g.inertia(1, 1), s.principal_inertia[1]),
              rel(g.inertia(2, 2), s.principal_inertia[2]));
  // The generic polyhedron distance gives the same answer on the box.
  expect_grid_matches(s, h, 1e-3);
}

TEST(Box, InvalidInputs) {
  expect_invalid([] { make_box(Vec3(1, 1, 1), 0.0); }, "rounding radius");
  expect_invalid([] { make_box(Vec3(1, 1, 1), -0.1); }, "rounding radius");
  expect_invalid([] { make_box(Vec3(1, 0.2, 1), 0.1); }, "size.y");
  expect_invalid([] { make_box(Vec3(1, 1, 0.1), 0.1); }, "size.z");
}

// ============================ General polyhedra ===================================

TEST(Polyhedron, CorePropertiesWithZeroRadius) {
  // Unit cube: V = 1, I = 1/6 about the centre.
  const Poly c = cube();
  const MassProperties mc = swept_mass_properties(c.v, c.f, 0.0);
  EXPECT_LT(rel(mc.volume, 1.0), 1e-15);
  EXPECT_LT(mc.centroid.norm(), 1e-15);
  EXPECT_LT((mc.inertia - Mat3::Identity() / 6.0).norm(), 1e-15);
  // Regular tetrahedron of edge a = 2 sqrt 2 (vertices of the cube [-1,1]^3):
  // V = a^3 / (6 sqrt 2) = 8/3, I = a^2 V / 20 (isotropic) = 8/15 * 8/3.
  const Poly t = regular_tetrahedron();
  const MassProperties mt = swept_mass_properties(t.v, t.f, 0.0);
  EXPECT_LT(rel(mt.volume, 8.0 / 3.0), 1e-15);
  EXPECT_LT((mt.inertia - 8.0 / 20.0 * 8.0 / 3.0 * Mat3::Identity()).norm(), 1e-14);
  // Octahedron |x|+|y|+|z| <= 1: V = 4/3, int x^2 = 4/3 * 1/10, I = 2 * that = 4/15.
  const Poly o = octahedron();
  const MassProperties mo = swept_mass_properties(o.v, o.f, 0.0);
  EXPECT_LT(rel(mo.volume, 4.0 / 3.0), 1e-15);
  EXPECT_LT((mo.inertia - 4.0 / 15.0 * Mat3::Identity()).norm(), 1e-14);
}

TEST(Polyhedron, SteinerVolume) {
  for (const auto& [name, p] : all_polyhedra())
    for (double r : {0.0, 0.01, 0.1, 0.3}) {
      const MassProperties mp = swept_mass_properties(p.v, p.f, r);
      EXPECT_LT(rel(mp.volume, steiner_volume(p.v, p.f, r)), 1e-10) << name << " r = " << r;
      if (r > 0) {
        const Shape s = make_convex_polyhedron(p.v, p.f, r);
        EXPECT_EQ(s.kind, "polyhedron");
        EXPECT_EQ(s.volume, mp.volume);
        EXPECT_EQ(static_cast<int>(s.vertices.size()) - static_cast<int>(s.edges.size()) +
                      static_cast<int>(s.faces.size()),
                  2)
            << name;
      }
    }
}

TEST(Polyhedron, BodyFrameIsConsistent) {
  for (const auto& [name, p] : all_polyhedra()) {
    const double r = 0.07;
    const Shape s = make_convex_polyhedron(p.v, p.f, r);
    const MassProperties mp = swept_mass_properties(p.v, p.f, r);
    const Mat3 rot = s.local_to_body.toRotationMatrix();
    EXPECT_GT(rot.determinant(), 0.0) << name;
    // Inertia in the body frame is diagonal with the principal moments.
    const Mat3 ib = rot * mp.inertia * rot.transpose();
    const double scale = mp.inertia.norm();
    EXPECT_LT((ib - Mat3(s.principal_inertia.asDiagonal())).norm(), 1e-12 * scale) << name;
    // Vertices and normals are the mapped input ones; centroid at the origin.
    double rmax = 0;
    for (std::size_t i = 0; i < p.v.size(); ++i) {
      EXPECT_LT((s.vertices[i] - rot * (p.v[i] - s.centroid_local)).norm(), 1e-14) << name;
      rmax = std::max(rmax, s.vertices[i].norm());
    }
    EXPECT_LT(rel(s.bounding_radius, rmax + r), 1e-15);
    for (std::size_t f = 0; f < p.f.size(); ++f)
      EXPECT_LT((s.face_normals[f] - rot * face_normal(p.v, p.f[f])).norm(), 1e-12) << name;
    const MassProperties mb = swept_mass_properties(s.vertices, s.faces, r);
    EXPECT_LT(mb.centroid.norm(), 1e-12 * s.bounding_radius) << name;
    // Edges: the unique undirected face edges, each exactly once.
    std::set<std::pair<int, int>> from_faces, listed;
    std::size_t corners = 0;
    for (const auto& f : p.f)
      for (std::size_t k = 0; k < f.size(); ++k, ++corners)
        from_faces.insert(std::minmax(f[k], f[(k + 1) % f.size()]));
    for (const auto& e : s.edges) listed.insert(std::minmax(e[0], e[1]));
    EXPECT_EQ(s.edges.size(), corners / 2) << name;
    EXPECT_EQ(listed, from_faces) << name;
  }
}

TEST(Polyhedron, TranslationInvariance) {
  const Vec3 t(10.0, -3.0, 7.0);
  for (const auto& [name, p] : all_polyhedra()) {
    std::vector<Vec3> moved = p.v;
    for (Vec3& x : moved) x += t;
    const Shape a = make_convex_polyhedron(p.v, p.f, 0.1);
    const Shape b = make_convex_polyhedron(moved, p.f, 0.1);
    EXPECT_LT(rel(b.volume, a.volume), 1e-12) << name;
    EXPECT_LT((b.centroid_local - (a.centroid_local + t)).norm(), 1e-12 * t.norm()) << name;
    const Vec3 ea = sorted(a.principal_inertia), eb = sorted(b.principal_inertia);
    for (int k = 0; k < 3; ++k) EXPECT_LT(rel(eb[k], ea[k]), 1e-10) << name;
  }
}

TEST(Polyhedron, RotationCovariance) {
  const Quat q(Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()));
  const Mat3 rot = q.toRotationMatrix();
  for (const auto& [name, p] : all_polyhedra()) {
    std::vector<Vec3> turned = p.v;
    for (Vec3& x : turned) x = rot * x;
    const MassProperties ma = swept_mass_properties(p.v, p.f, 0.15);
    const MassProperties mb = swept_mass_properties(turned, p.f, 0.15);
    EXPECT_LT(rel(mb.volume, ma.volume), 1e-12) << name;
    EXPECT_LT((mb.centroid - rot * ma.centroid).norm(), 1e-12) << name;
    EXPECT_LT((mb.inertia - rot * ma.inertia * rot.transpose()).norm(), 1e-12 * ma.inertia.norm())
        << name;
    const Shape a = make_convex_polyhedron(p.v, p.f, 0.15);
    const Shape b = make_convex_polyhedron(turned, p.f, 0.15);
    const Vec3 ea = sorted(a.principal_inertia), eb = sorted(b.principal_inertia);
    for (int k = 0; k < 3; ++k) EXPECT_LT(rel(eb[k], ea[k]), 1e-10) << name;
  }
}

TEST(Polyhedron, GridQuadratureAgrees) {
  const Poly fr = pentagonal_frustum();
  const Shape s = make_convex_polyhedron(fr.v, fr.f, 0.2);
  expect_grid_matches(s, 0.012, 1e-3);
  const Poly pp = parallelepiped();
  expect_grid_matches(make_convex_polyhedron(pp.v, pp.f, 0.1), 0.008, 1e-3);
  // Rounding radius larger than the core: the vertex ball sectors (irregular
  // spherical triangles) carry most of the mass, so their moments are what is tested.
  const Poly t = irregular_tetrahedron();
  expect_grid_matches(make_convex_polyhedron(t.v, t.f, 0.8), 0.01, 1e-3);
}

TEST(Polyhedron, Deterministic) {
  const Poly p = pentagonal_frustum();
  const Shape a = make_convex_polyhedron(p.v, p.f, 0.1);
  const Shape b = make_convex_polyhedron(p.v, p.f, 0.1);
  EXPECT_EQ(std::memcmp(&a.volume, &b.volume, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.principal_inertia.data(), b.principal_inertia.data(), 3 * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(a.local_to_body.coeffs().data(), b.local_to_body.coeffs().data(),
                        4 * sizeof(double)),
            0);
}

TEST(Polyhedron, InvalidInputs) {
  const Poly c = cube();
  // Zero rounding radius.
  expect_invalid([&] { make_convex_polyhedron(c.v, c.f, 0.0); }, "rounding radius");
  // Too few vertices / faces.
  expect_invalid([&] { make_convex_polyhedron({c.v[0], c.v[1], c.v[2]}, {{0, 1, 2}}, 0.1); },
                 "at least 4 vertices");
  // Bad and duplicate indices.
  {
    Faces f = c.f;
    f[2][1] = 8;
    expect_invalid([&] { make_convex_polyhedron(c.v, f, 0.1); }, "face 2 refers to vertex 8");
    f = c.f;
    f[3][2] = f[3][0];
    expect_invalid([&] { make_convex_polyhedron(c.v, f, 0.1); }, "face 3 lists vertex");
  }
  // Open mesh: a cube without its top face.
  {
    Faces f = c.f;
    f.pop_back();
    expect_invalid([&] { make_convex_polyhedron(c.v, f, 0.1); }, "open mesh");
  }
  // One face listed clockwise.
  {
    Faces f = c.f;
    std::reverse(f[4].begin(), f[4].end());
    expect_invalid([&] { make_convex_polyhedron(c.v, f, 0.1); }, "same direction");
  }
  // All faces clockwise (inside-out).
  {
    Faces f = c.f;
    for (auto& x : f) std::reverse(x.begin(), x.end());
    expect_invalid([&] { make_convex_polyhedron(c.v, f, 0.1); }, "inward normal");
  }
  // Non-planar face: one cube vertex moved by 1e-4 of the size.
  {
    std::vector<Vec3> v = c.v;
    v[7] += Vec3(1e-4, 2e-4, -1e-4);
    expect_invalid([&] { make_convex_polyhedron(v, c.f, 0.1); }, "not planar");
  }
  // Non-convex: octahedron with one vertex pushed inside (planar triangles).
  {
    Poly o = octahedron();
    o.v[0] = Vec3(-0.2, 0, 0);
    expect_invalid([&] { make_convex_polyhedron(o.v, o.f, 0.1); }, "not convex");
  }
  // Unused vertex.
  {
    std::vector<Vec3> v = c.v;
    v.push_back(Vec3::Zero());
    expect_invalid([&] { make_convex_polyhedron(v, c.f, 0.1); }, "vertex 8 is not used");
  }
}

// ========================= Unit-system independence ===============================

TEST(Units, ScalingIsExactlyRelative) {
  // The default sector described in m, mm and um: volume ~ L^3, inertia ~ L^5, and
  // no validation tolerance depends on the unit.
  const Shape m = make_shell_sector(ShellGeometry{});
  for (double k : {1e3, 1e-3, 1e6}) {
    ShellGeometry g;
    g.outer_radius *= k;
    g.inner_radius *= k;
    g.length *= k;
    g.rounding_radius *= k;
    const Shape s = make_shell_sector(g);
    EXPECT_LT(rel(s.volume, m.volume * k * k * k), 1e-13) << k;
    for (int i = 0; i < 3; ++i)
      EXPECT_LT(rel(s.principal_inertia[i], m.principal_inertia[i] * std::pow(k, 5)), 1e-13) << k;
  }
  const Poly fr = pentagonal_frustum();
  const Shape a = make_convex_polyhedron(fr.v, fr.f, 0.1);
  for (double k : {1e3, 1e-6}) {
    std::vector<Vec3> v = fr.v;
    for (Vec3& x : v) x *= k;
    const Shape b = make_convex_polyhedron(v, fr.f, 0.1 * k);
    EXPECT_LT(rel(b.volume, a.volume * k * k * k), 1e-13) << k;
    const Vec3 ea = sorted(a.principal_inertia), eb = sorted(b.principal_inertia);
    for (int i = 0; i < 3; ++i) EXPECT_LT(rel(eb[i], ea[i] * std::pow(k, 5)), 1e-12) << k;
  }
  const Shape bm = make_box(Vec3(0.03, 0.02, 0.015), 0.0025);
  const Shape bmm = make_box(Vec3(30, 20, 15), 2.5);
  EXPECT_LT(rel(bmm.volume, bm.volume * 1e9), 1e-13);
  for (int i = 0; i < 3; ++i)
    EXPECT_LT(rel(bmm.principal_inertia[i], bm.principal_inertia[i] * 1e15), 1e-13);
}

}  // namespace
}  // namespace tube
