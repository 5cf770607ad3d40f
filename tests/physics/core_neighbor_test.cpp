// The Verlet neighbour list must be invisible to the physics:
//
// 1. Tangential history survives rebuilds. A box sticks on an inclined plane
//    (theta = 0.8 atan(mu)), its tangential springs loaded with m g sin(theta) in
//    total; the plane (and the box with it, by giving the box the same initial
//    velocity: Galilean invariance) moves slowly along the slope, so the list is
//    rebuilt again and again (skin 1 um) while nothing physical changes. The
//    friction force the box exerts on the plane must be continuous across every
//    rebuild: if a rebuild dropped the history, the spring would restart from 0,
//    a jump of m g sin(theta) (~2e-2 N here); we require < 1e-9 N, the level of the
//    settled state's step-to-step changes.
//
// 2. No contact is ever missed. Two spheres approach at 2 m/s with a 10 um skin:
//    they close 6 um per step, so they cross the skin in under 2 steps and the
//    list is rebuilt almost every step during the approach. The collision must
//    still happen in full: undamped, restitution 1 to 1e-3, and the contact lasts
//    pi sqrt(m_eff / k_n) to 2 dt.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::expect_clean;
using phys::kPi;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kRho = 2000;
constexpr double kKn = 5.5e6;
constexpr double kG = 9.81;

TEST(Neighbor, TangentialHistorySurvivesRebuilds) {
  const double mu = 0.3, theta = 0.8 * std::atan(mu), dt = 5e-7;
  WorldSettings s = phys::base_settings(kKn, dt);
  s.gravity = Vec3(0, 0, -kG);
  s.wall_friction = mu;
  s.normal_damping = 0.5;
  s.neighbor_skin = 1e-6;
  World w(s);
  const Quat q(Eigen::AngleAxisd(theta, Vec3::UnitY()));
  const Vec3 n = q * Vec3::UnitZ(), down = q * Vec3::UnitX();
  const Vec3 V = 2e-3 * down;  // slope velocity along itself (m/s)
  Wall slope = phys::plane_wall("slope", Vec3::Zero(), n);
  slope.velocity = V;
  w.add_wall(slope);
  const Vec3 size(0.02, 0.02, 0.01);
  const double r = 0.001;
  const int b = w.add_body(w.add_shape(make_box(size, r)), kRho, (0.5 * size.z()) * n, q, V,
                           Vec3::Zero(), false);
  // Settle (see core_slope_test.cpp: stuck and at rest relative to the plane
  // after ~5 ms), then watch 10 ms more: the box and the plane move 2 x 2e-3 m/s
  // x dt = 2e-9 m of list motion per step, a rebuild every ~500 steps.
  w.run(10000);
  ASSERT_EQ(w.stats().active_contacts, 4);
  const double m = w.mass(b);
  const double ft_expected = m * kG * std::sin(theta);
  Vec3 f_prev = w.walls()[0].force;
  std::int64_t rebuilds_prev = w.stats().rebuilds;
  const std::int64_t rebuilds0 = rebuilds_prev;
  double max_jump_rebuild = 0, max_jump_other = 0;
  int rebuild_steps = 0;
  for (int k = 0; k < 20000; ++k) {
    w.step();
    const Vec3 f = w.walls()[0].force;
    const double jump = (f - f_prev).norm();
    if (w.stats().rebuilds != rebuilds_prev) {
      ++rebuild_steps;
      max_jump_rebuild = std::max(max_jump_rebuild, jump);
    } else {
      max_jump_other = std::max(max_jump_other, jump);
    }
    f_prev = f;
    rebuilds_prev = w.stats().rebuilds;
  }
  const Vec3 f = w.walls()[0].force;
  std::printf("history: %d rebuilds in 20000 steps, friction force %.9f N (m g sin %.9f), "
              "max step jump at rebuilds %.3e N, elsewhere %.3e N, box moved %.4e m (plane %.4e)\n",
              rebuild_steps, f.dot(down), ft_expected, max_jump_rebuild, max_jump_other,
              (w.position(b) - 0.5 * size.z() * n).dot(down), w.walls()[0].point.dot(down));
  EXPECT_GT(w.stats().rebuilds - rebuilds0, 20);
  EXPECT_LT(max_jump_rebuild, 1e-9);
  EXPECT_LT(phys::rel_err(f.dot(down), ft_expected), 1e-6);
  // It rode along: still stuck to the moving plane.
  EXPECT_LT((w.velocity(b) - V).norm(), 1e-9);
  EXPECT_EQ(w.stats().active_contacts, 4);
  expect_clean(w);
}

TEST(Neighbor, FastApproachNeverMissesTheContact) {
  const double R = 0.01, kn = 5.5e4, v = 1.0;
  WorldSettings s = phys::base_settings(kn, 3e-6);
  s.neighbor_skin = 1e-5;
  World w(s);
  const int sh = w.add_shape(make_sphere(R));
  const double gap = 1e-3;  // ~170 steps of approach, ~100 skins
  const int a = phys::add_free_body(w, sh, kRho, Vec3(-R - gap / 2, 0, 0), Vec3(v, 0, 0));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(R + gap / 2, 0, 0), Vec3(-v, 0, 0));
  const double meff = 0.5 * w.mass(a);
  const double tc = kPi * std::sqrt(meff / kn);
  std::int64_t active_steps = 0;
  bool touched = false;
  std::int64_t rebuilds_before_contact = 0;
  for (int n = 0; n < 2000; ++n) {
    w.step();
    if (w.stats().active_contacts > 0) {
      if (!touched) rebuilds_before_contact = w.stats().rebuilds;
      touched = true;
      ++active_steps;
    } else if (touched) {
      break;
    }
  }
  ASSERT_TRUE(touched);
  const double e = (w.velocity(b).x() - w.velocity(a).x()) / (2 * v);
  std::printf("fast approach: %lld rebuilds before contact, duration %.4e s (analytic %.4e), "
              "e %.6f\n",
              static_cast<long long>(rebuilds_before_contact), active_steps * s.dt, tc, e);
  EXPECT_GT(rebuilds_before_contact, 50);
  EXPECT_NEAR(e, 1.0, 1e-3);
  EXPECT_NEAR(active_steps * s.dt, tc, 2 * s.dt);
  expect_clean(w);
}

}  // namespace
}  // namespace tube
