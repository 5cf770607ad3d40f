// Static equilibrium under gravity. At rest the contact forces balance the
// weight, and with the linear law each normal spring carries its share:
//   sphere on a plane:        k_n delta = m g                 -> delta = m g / k_n
//   box face-down on a plane: 4 vertex spheres, by symmetry   -> delta = m g / (4 k_n)
//                             centre height z = h_z + r - delta (h_z = core half height)
//   box on a fixed box face:  4 vertex-face contacts           -> same delta, between
//                             the core planes: gap 2 r - delta
// and the force on the support is exactly m g. The discrete equilibrium is exact
// (forces are evaluated at the positions), so the only error is what is left of
// the damped transient: with zeta = 0.5 it decays as exp(-zeta omega t), ~1e-10 after
// the settling times used here. Tolerances: 1e-3 relative on delta (~1e-12 m of
// ~1e-8 m), 1e-6 relative on the support force.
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

WorldSettings settling_settings(double dt) {
  WorldSettings s = phys::base_settings(kKn, dt);
  s.gravity = Vec3(0, 0, -kG);
  s.normal_damping = 0.5;
  s.numerical_damping = 0.3;
  s.friction = s.wall_friction = 0.3;
  return s;
}

using Rest = phys::PhysicsTest;

TEST_F(Rest, SphereOnPlane) {
  const double R = 0.01;
  TestWorld w(settling_settings(1e-6));
  const int sh = w.add_shape(make_sphere(R));
  // Start just touching, at rest: it sinks to the static overlap.
  const int b = phys::add_free_body(w, sh, kRho, Vec3(0, 0, R));
  w.add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  ASSERT_LT(w.params().dt, 0.2 * w.critical_time_step());
  w.run(4000);  // 4 ms = 16 undamped periods; exp(-zeta omega t) ~ 1e-22
  const double m = w.mass(b);
  const double delta_an = m * kG / kKn;
  const double delta = R - w.position(b).z();
  std::printf("sphere: delta %.6e (analytic %.6e), wall Fz %.9f (m g %.9f), contacts %lld\n",
              delta, delta_an, w.walls()[0].force.z(), m * kG,
              static_cast<long long>(w.stats().active_contacts));
  EXPECT_LT(rel_err(delta, delta_an), 1e-3);
  EXPECT_EQ(w.stats().active_contacts, 1);
  EXPECT_EQ(phys::active_wall_contacts(w), 1);
  // The wall takes the weight, pointing down (force the bodies exert on it).
  EXPECT_LT(rel_err(-w.walls()[0].force.z(), m * kG), 1e-6);
  EXPECT_LT(w.velocity(b).norm(), 1e-9);
}

TEST_F(Rest, BoxFaceDownOnPlane) {
  const Vec3 size(0.02, 0.03, 0.01);
  const double r = 0.001;
  const double hz = 0.5 * size.z() - r;
  TestWorld w(settling_settings(5e-7));
  const int sh = w.add_shape(make_box(size, r));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(0, 0, hz + r));
  w.add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  ASSERT_LT(w.params().dt, 0.5 * w.critical_time_step());
  w.run(6000);  // 3 ms; omega = sqrt(4 k_n/m) = 4.3e4 rad/s, zeta omega t ~ 65
  const double m = w.mass(b);
  const double delta_an = m * kG / (4 * kKn);
  const double delta = hz + r - w.position(b).z();
  std::printf("box: delta %.6e (analytic %.6e), wall Fz %.9f (m g %.9f), contacts %lld\n",
              delta, delta_an, w.walls()[0].force.z(), m * kG,
              static_cast<long long>(w.stats().active_contacts));
  EXPECT_LT(rel_err(delta, delta_an), 1e-3);
  EXPECT_EQ(w.stats().active_contacts, 4);
  EXPECT_EQ(phys::active_wall_contacts(w), 4);
  EXPECT_LT(rel_err(-w.walls()[0].force.z(), m * kG), 1e-6);
  EXPECT_LT(std::hypot(w.walls()[0].force.x(), w.walls()[0].force.y()), 1e-9 * m * kG);
  // Flat: no tilt, no spin.
  EXPECT_LT((w.orientation(b).toRotationMatrix() - Mat3::Identity()).norm(), 1e-9);
  EXPECT_LT(w.velocity(b).norm(), 1e-9);
  EXPECT_LT(w.angular_velocity(b).norm(), 1e-6);
}

// A small box on the top face of a larger fixed (driven, zero-velocity) box: its 4
// bottom vertex spheres sit on the big box's top face (vertex-face contacts; the
// vertices project 10 mm inside the face, so no edge or vertex of the big box is
// within reach). Same equilibrium, gap between the core planes 2 r - delta.
TEST_F(Rest, BoxOnBoxFace) {
  const double r = 0.001;
  const Vec3 big(0.04, 0.04, 0.01), small(0.02, 0.02, 0.01);
  const double hb = 0.5 * big.z() - r, ht = 0.5 * small.z() - r;
  TestWorld w(settling_settings(5e-7));
  const int sb = w.add_shape(make_box(big, r));
  const int st = w.add_shape(make_box(small, r));
  const int base = w.add_body(sb, kRho, Vec3::Zero(), Quat::Identity(), Vec3::Zero(),
                              Vec3::Zero(), true);
  const double z0 = hb + 2 * r + ht;  // just touching
  const int top = phys::add_free_body(w, st, kRho, Vec3(0, 0, z0));
  ASSERT_LT(w.params().dt, 0.5 * w.critical_time_step());
  w.run(6000);
  const double m = w.mass(top);
  const double delta_an = m * kG / (4 * kKn);
  const double delta = z0 - w.position(top).z();
  std::printf("box on box: delta %.6e (analytic %.6e), base Fz %.9f (-m g %.9f), VF %d of %lld\n",
              delta, delta_an, w.contact_force(base).z(), -m * kG,
              static_cast<int>(w.contact_counts().active_vf),
              static_cast<long long>(w.stats().active_contacts));
  EXPECT_LT(rel_err(delta, delta_an), 1e-3);
  EXPECT_EQ(w.stats().active_contacts, 4);
  EXPECT_EQ(static_cast<int>(w.contact_counts().active_vf), 4);
  // The fixed base takes the weight through its contact force (reaction).
  EXPECT_LT(rel_err(-w.contact_force(base).z(), m * kG), 1e-6);
  EXPECT_LT(rel_err(w.contact_force(top).z(), m * kG), 1e-6);
  EXPECT_EQ(w.position(base), Vec3::Zero());
  EXPECT_LT(w.velocity(top).norm(), 1e-9);
}

}  // namespace
}  // namespace tube
