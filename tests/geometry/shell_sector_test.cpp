// The shell sector (make_shell_sector, DESIGN.md section 2): the default geometry
// reproduces the design values, its core vertices lie on the design circles, its
// mass properties match the grid quadrature, and bad parameters are refused.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "geometry/shape.hpp"
#include "shape_test_util.hpp"

namespace tube {
namespace {

using namespace shape_test;

// ============================== Shell sector ======================================

TEST(ShellSector, DefaultGeometry) {
  const ShellGeometry g;
  const Shape s = make_shell_sector(g);
  std::printf("  default sector: volume %.9e m^3 (DESIGN.md: 1.48321e-7), cluster %.9e m^3\n",
              s.volume, 12 * s.volume);
  std::printf("  principal moments / density: %.9e %.9e %.9e m^5\n", s.principal_inertia[0],
              s.principal_inertia[1], s.principal_inertia[2]);
  std::printf("  centroid (shell frame): %.9e %.9e %.9e m, bounding radius %.9e m\n",
              s.centroid_local[0], s.centroid_local[1], s.centroid_local[2], s.bounding_radius);
  EXPECT_EQ(s.kind, "shell_sector");
  EXPECT_EQ(s.radius, g.rounding_radius);
  EXPECT_EQ(s.vertices.size(), 8u);
  EXPECT_EQ(s.edges.size(), 12u);
  EXPECT_EQ(s.faces.size(), 6u);
  EXPECT_LT(rel(s.volume, 1.48321e-7), 1e-3);
  EXPECT_LT(rel(12 * s.volume, 1.77986e-6), 1e-3);
  // Tighter: the values quoted in DESIGN.md have 6 digits.
  EXPECT_LT(rel(s.volume, 1.48321e-7), 1e-5);
  // Mirror symmetries y -> -y and z -> -z: centroid on the +x axis, axes kept.
  EXPECT_LT(std::abs(s.centroid_local.y()) + std::abs(s.centroid_local.z()),
            1e-14 * g.outer_radius);
  EXPECT_GT(s.centroid_local.x(), g.inner_radius);
  EXPECT_LT(s.centroid_local.x(), g.outer_radius);
  EXPECT_TRUE(s.local_to_body.isApprox(Quat::Identity(), 1e-15));
}

TEST(ShellSector, CoreVerticesOnTheDesignCircles) {
  const ShellGeometry g;
  const Shape s = make_shell_sector(g);
  const Mat3 to_local = s.local_to_body.toRotationMatrix().transpose();
  const double half = kPi / g.sectors;
  const Vec3 n_plus(-std::sin(half), std::cos(half), 0);  // normal of the +pi/N cut plane
  const Vec3 n_minus(-std::sin(half), -std::cos(half), 0);
  const double r = g.rounding_radius;
  int inner = 0, outer = 0;
  for (const Vec3& vb : s.vertices) {
    const Vec3 p = to_local * vb + s.centroid_local;
    const double rho = std::hypot(p.x(), p.y());
    if (rel(rho, g.inner_radius + r) < 1e-12) ++inner;
    if (rel(rho, g.outer_radius - r) < 1e-12) ++outer;
    EXPECT_LT(rel(std::abs(p.z()), g.length / 2 - r), 1e-12);
    // Offset by exactly r inside the cut plane on its own side.
    const double d = p.y() > 0 ? n_plus.dot(p) : n_minus.dot(p);
    EXPECT_LT(rel(-d, r), 1e-12);
  }
  EXPECT_EQ(inner, 4);
  EXPECT_EQ(outer, 4);
}

TEST(ShellSector, GridQuadratureAgrees) {
  const Shape s = make_shell_sector(ShellGeometry{});
  expect_grid_matches(s, 17e-3 / 400, 1e-3);
}

TEST(ShellSector, OtherGeometries) {
  // A few valid variants: Steiner volume against the independent formula.
  for (int n : {3, 6, 12, 20}) {
    ShellGeometry g;
    g.sectors = n;
    const Shape s = make_shell_sector(g);
    std::vector<Vec3> v = s.vertices;
    EXPECT_LT(rel(s.volume, steiner_volume(v, s.faces, g.rounding_radius)), 1e-10) << n;
  }
}

TEST(ShellSector, InvalidInputs) {
  auto with = [](auto change) {
    ShellGeometry g;
    change(g);
    return g;
  };
  expect_invalid([&] { make_shell_sector(with([](ShellGeometry& g) { g.sectors = 2; })); },
                 "sectors");
  expect_invalid(
      [&] { make_shell_sector(with([](ShellGeometry& g) { g.rounding_radius = 0; })); },
      "rounding_radius");
  expect_invalid([&] { make_shell_sector(with([](ShellGeometry& g) { g.inner_radius = 0; })); },
                 "inner_radius");
  expect_invalid(
      [&] { make_shell_sector(with([](ShellGeometry& g) { g.outer_radius = 6.0e-3; })); },
      "outer_radius");
  expect_invalid(
      [&] { make_shell_sector(with([](ShellGeometry& g) { g.outer_radius = 7.0e-3; })); },
      "wall thickness");
  expect_invalid([&] { make_shell_sector(with([](ShellGeometry& g) { g.length = 1.0e-3; })); },
                 "length");
  // Too many sectors for the rounding radius: asin(0.5/6.6) = 0.0758 > pi/50.
  expect_invalid([&] { make_shell_sector(with([](ShellGeometry& g) { g.sectors = 50; })); },
                 "cross");
}

}  // namespace
}  // namespace tube
