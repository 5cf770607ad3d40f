// A rounded box on an inclined plane (plane normal tilted by theta from the
// vertical about y, gravity vertical), Coulomb coefficient mu = wall_friction.
//
// Rigid-block statics/dynamics: the block sticks when tan(theta) < mu; otherwise
// it slides down the slope with
//   a = g (sin(theta) - mu cos(theta))
// (the friction is mu N at every sliding contact and N = m g cos(theta) in total).
//
// Set-up: the box starts exactly touching (its bottom face on the plane), at
// rest, with its bottom face parallel to the plane; the normal dashpot
// (zeta = 0.5) removes the normal transient within ~0.2 ms, numerical damping is
// off (it would bias the sliding acceleration).
//
// Stick (theta = 0.8 atan(mu)): the contact springs only creep elastically. The
// equilibrium stretch of the 4 tangential springs is
//   u_eq = m g sin(theta) / (4 k_t)   (~1e-9 m here, box size 2e-2 m).
// Tangential springs are undamped, so the box oscillates about u_eq; starting
// from u = 0 with the normal force still building up, the first swing may reach
// the Coulomb cap and slip a little: with a cap F_c = mu m g cos(theta) = 1.26 F_g
// (F_g = m g sin(theta)), a rigid-block estimate of the first swing gives
// u_max = F_c/K + (F_c/K)(F_g - F_c/2)/(F_c - F_g) ~ 3 u_eq (K = 4 k_t), after which
// the dashpots, coupled through the rocking of the box, settle it. We check the
// displacement along the slope stays below 4 u_eq (~3e-9 m, 1.6e-7 of the box
// size, against ~1e-4 m of sliding over the same time), that it does not grow over
// the second half of the run (no creep: < 2 u_eq), and that the force on the
// slope is then exactly the weight.
//
// Slide (theta = 1.3 atan(mu)): the acceleration is measured from the velocity
// along the slope between 5 ms and 15 ms; 1 %.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::rel_err;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kRho = 2000;
constexpr double kKn = 5.5e6;
constexpr double kG = 9.81;
constexpr double kMu = 0.3;

struct SlopeScene {
  TestWorld w;
  int box;
  Vec3 down;  // unit vector down the slope
  Vec3 x0;
  double theta;
  explicit SlopeScene(double theta_, double dt) : w(make_settings(dt)), theta(theta_) {
    const Vec3 size(0.02, 0.02, 0.01);
    const double r = 0.001;
    const double hz = 0.5 * size.z() - r;
    const Quat q(Eigen::AngleAxisd(theta, Vec3::UnitY()));
    const Vec3 n = q * Vec3::UnitZ();  // (sin theta, 0, cos theta)
    down = q * Vec3::UnitX();          // (cos theta, 0, -sin theta)
    w.add_wall(phys::plane_wall("slope", Vec3::Zero(), n));
    const int sh = w.add_shape(make_box(size, r));
    x0 = (hz + r) * n;
    box = w.add_body(sh, kRho, x0, q, Vec3::Zero(), Vec3::Zero(), false);
  }
  static WorldSettings make_settings(double dt) {
    WorldSettings s = phys::base_settings(kKn, dt);
    s.gravity = Vec3(0, 0, -kG);
    s.wall_friction = kMu;
    s.normal_damping = 0.5;
    return s;
  }
  double along() const { return (w.position(box) - x0).dot(down); }
};

using Slope = phys::PhysicsTest;

TEST_F(Slope, SticksBelowFrictionAngle) {
  const double theta = 0.8 * std::atan(kMu);
  SlopeScene sl(theta, 5e-7);
  ASSERT_LT(sl.w.params().dt, 0.5 * sl.w.critical_time_step());
  const double m = sl.w.mass(sl.box);
  const double u_eq = m * kG * std::sin(theta) / (4 * kKn);  // k_t = k_n
  const int steps = 20000;  // 10 ms
  double max_abs = 0, mid = 0, max_late_change = 0;
  for (int n = 1; n <= steps; ++n) {
    sl.w.step();
    max_abs = std::max(max_abs, std::abs(sl.along()));
    if (n == steps / 2) mid = sl.along();
    if (n > steps / 2) max_late_change = std::max(max_late_change, std::abs(sl.along() - mid));
  }
  // Force the box exerts on the slope: its weight, split into m g sin(theta)
  // down the slope (carried by friction) and m g cos(theta) into the plane.
  const Vec3 f = sl.w.walls()[0].force;
  const Vec3 n = sl.w.walls()[0].normal;
  std::printf("stick: max |u| %.3e, late change %.3e, u_eq %.3e; contacts %lld; "
              "wall force along %.9f (m g sin %.9f) into %.9f (m g cos %.9f)\n",
              max_abs, max_late_change, u_eq, static_cast<long long>(sl.w.stats().active_contacts),
              f.dot(sl.down), m * kG * std::sin(theta), -f.dot(n), m * kG * std::cos(theta));
  EXPECT_LT(max_abs, 4 * u_eq);
  EXPECT_LT(max_late_change, 2 * u_eq);
  // Settled by the end (the rocking couples the tangential springs to the normal
  // dashpots): the wall force is the weight to 1e-6.
  EXPECT_LT(rel_err(f.dot(sl.down), m * kG * std::sin(theta)), 1e-6);
  EXPECT_LT(rel_err(-f.dot(n), m * kG * std::cos(theta)), 1e-6);
  EXPECT_EQ(sl.w.stats().active_contacts, 4);
}

TEST_F(Slope, SlidesAboveFrictionAngle) {
  const double theta = 1.3 * std::atan(kMu);
  SlopeScene sl(theta, 5e-7);
  ASSERT_LT(sl.w.params().dt, 0.5 * sl.w.critical_time_step());
  const double a_an = kG * (std::sin(theta) - kMu * std::cos(theta));
  const double dt = sl.w.params().dt;
  const int n1 = static_cast<int>(std::lround(5e-3 / dt));
  const int n2 = static_cast<int>(std::lround(15e-3 / dt));
  sl.w.run(n1);
  const double v1 = sl.w.velocity(sl.box).dot(sl.down);
  sl.w.run(n2 - n1);
  const double v2 = sl.w.velocity(sl.box).dot(sl.down);
  const double a = (v2 - v1) / ((n2 - n1) * dt);
  std::printf("slide: a %.6f (analytic %.6f), contacts %lld, omega %.3e\n", a, a_an,
              static_cast<long long>(sl.w.stats().active_contacts),
              sl.w.angular_velocity(sl.box).norm());
  EXPECT_LT(rel_err(a, a_an), 0.01);
  EXPECT_EQ(sl.w.stats().active_contacts, 4);  // slides flat, does not tip
  // Still on the plane: no drift off it, and sliding along the fall line.
  EXPECT_LT(std::abs(sl.w.velocity(sl.box).y()), 1e-9);
}

}  // namespace
}  // namespace tube
