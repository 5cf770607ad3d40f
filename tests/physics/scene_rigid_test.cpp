// Rigid groups (World::add_rigid_group): a shell moving as one rigid body.
// Free rotation keeps angular momentum and energy and the members' relative
// placement; a rigid shell resting on a floor sits where the bonded one does
// (the bonds' elastic give is ~m g / k_I); checkpoints and thread counts give
// the same bits.
#include <gtest/gtest.h>

#include <cmath>

#include <omp.h>

#include "physics_util.hpp"
#include "scene/shells.hpp"

namespace tube::phys {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

struct ShellWorld {
  TestWorld w;
  std::vector<int> bodies;
  ShellWorld(const WorldSettings& s, bool rigid, const Vec3& c, const Quat& q, const Vec3& v,
             const Vec3& omega)
      : w(s) {
    const ShellGeometry g;
    const int sector = w.add_shape(make_shell_sector(g));
    StrengthSampler strengths(BondSettings{}, 1);
    bodies = add_shell(w, sector, g.sectors, 2000, c, q, v, omega, 0, strengths);
    if (rigid) w.add_rigid_group(bodies);
  }
};

Vec3 total_angular_momentum(const World& w) {
  Vec3 l = Vec3::Zero();
  for (int b = 0; b < w.body_count(); ++b)
    l += w.angular_momentum(b) + w.mass(b) * w.position(b).cross(w.velocity(b));
  return l;
}

using RigidGroup = phys::PhysicsTest;

TEST_F(RigidGroup, FreeTumblingShellKeepsMomentumEnergyAndShape) {
  WorldSettings s = base_settings(5.5e6, 5e-7);
  const Quat q(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()));
  ShellWorld sw(s, true, Vec3(0.1, 0, 0), q, Vec3(0.2, -0.1, 0.05), Vec3(30, -50, 80));
  World& w = sw.w;
  ASSERT_EQ(w.rigid_group_count(), 1);
  w.prepare();
  const Vec3 l0 = total_angular_momentum(w);
  const double e0 = w.kinetic_energy();
  const double d01 = (w.position(0) - w.position(1)).norm(), d06 = (w.position(0) - w.position(6)).norm();
  w.run(20000);  // 10 ms: about a turn
  EXPECT_LT((total_angular_momentum(w) - l0).norm() / l0.norm(), 1e-10);
  EXPECT_LT(std::abs(w.kinetic_energy() - e0) / e0, 1e-10);
  EXPECT_NEAR((w.position(0) - w.position(1)).norm(), d01, 1e-14);
  EXPECT_NEAR((w.position(0) - w.position(6)).norm(), d06, 1e-14);
  // The members' velocities are the rigid field v + w x r.
  const Vec3 wv = w.angular_velocity(0);
  for (int b = 1; b < w.body_count(); ++b) {
    EXPECT_LT((w.angular_velocity(b) - wv).norm(), 1e-12 * wv.norm());
    const Vec3 rel = w.velocity(b) - w.velocity(0) - wv.cross(w.position(b) - w.position(0));
    EXPECT_LT(rel.norm(), 1e-12);
  }
  EXPECT_EQ(w.broken_interfaces(), 0);
}

TEST_F(RigidGroup, RestsOnAFloorWhereTheBondedShellRests) {
  // Axis horizontal, lowest skin touching the floor; damped, under gravity.
  WorldSettings s = base_settings(5.5e6, 2e-7);
  s.gravity = Vec3(0, 0, -9.81);
  s.normal_damping = 0.3;
  s.numerical_damping = 0.3;
  s.friction = 0.3;
  s.wall_friction = 0.3;
  const Quat axis_y(Eigen::AngleAxisd(-M_PI / 2, Vec3::UnitX()));
  double z[2];
  for (int rigid = 0; rigid < 2; ++rigid) {
    ShellWorld sw(s, rigid == 1, Vec3(0, 0, 0.0085), axis_y, Vec3::Zero(), Vec3::Zero());
    sw.w.add_wall(plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
    sw.w.run(200000);  // 40 ms: dropped ~0.2 mm onto its lowest flat, then at rest
    double zc = 0, m = 0;
    for (int b = 0; b < sw.w.body_count(); ++b) {
      zc += sw.w.mass(b) * sw.w.position(b).z();
      m += sw.w.mass(b);
    }
    z[rigid] = zc / m;
    EXPECT_LT(sw.w.kinetic_energy(), 1e-10);
  }
  // The bonded ring gives by about its weight over the bond stiffness.
  EXPECT_NEAR(z[0], z[1], 1e-7);
}

TEST_F(RigidGroup, CheckpointAndThreadsGiveTheSameBits) {
  WorldSettings s = base_settings(5.5e6, 5e-7);
  s.gravity = Vec3(0, 0, -9.81);
  s.friction = 0.3;
  s.wall_friction = 0.3;
  s.numerical_damping = 0.1;
  s.parallel_min = 1;
  auto make = [&]() {
    auto sw = std::make_unique<ShellWorld>(s, true, Vec3(0, 0, 0.0125), Quat(Eigen::AngleAxisd(1.0, Vec3(1, 1, 0).normalized())),
                                           Vec3(0.3, 0, -0.5), Vec3(5, 0, 9));
    sw->w.add_wall(plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
    return sw;
  };
  auto a = make();
  omp_set_num_threads(1);
  a->w.run(8000);
  const std::string blob = a->w.save_state();
  a->w.run(3000);
  auto b = make();
  b->w.load_state(blob);
  omp_set_num_threads(2);
  b->w.run(3000);
  omp_set_num_threads(1);
  EXPECT_EQ(a->w.state_hash(), b->w.state_hash());
  // It has hit the floor: free fall would have it at -0.5 - g t = -0.55 m/s.
  EXPECT_GT(a->w.velocity(0).z(), -0.5);
  // Dissolved, the shell goes on as 12 bonded sectors from the same motion.
  const Vec3 l0 = total_angular_momentum(a->w);
  a->w.dissolve_rigid_groups();
  a->w.prepare();
  EXPECT_LT((total_angular_momentum(a->w) - l0).norm(), 1e-12 + 1e-9 * l0.norm());
  a->w.run(2000);
  EXPECT_EQ(a->w.broken_interfaces(), 0);
}

}  // namespace
}  // namespace tube::phys
