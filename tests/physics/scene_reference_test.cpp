// Reference values (reference_values.hpp): small scenes of the physics tests run a
// fixed number of steps and their state is compared, to 17 significant digits,
// with tests/reference/<scene>.json. The analytic tests say whether the physics is
// right; these say whether a change moved it at all.
// Regenerate: TUBE_UPDATE_REFERENCE=1 ctest --test-dir build -R Reference
// (scene_ prefix: tube_scene brings the JSON library the files are read with.)
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "checkpoint_scene.hpp"
#include "physics_util.hpp"
#include "reference_values.hpp"

namespace tube::phys {
namespace {

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

using Reference = PhysicsTest;

// The World's state at each of `steps` (ascending), named "step_<n>".
std::vector<ReferenceRecord> records_at(World& w, const std::vector<std::int64_t>& steps) {
  w.prepare();
  std::vector<ReferenceRecord> out;
  for (const std::int64_t n : steps) {
    while (w.step_count() < n) w.step();
    out.push_back(record_world("step_" + std::to_string(n), w));
  }
  return out;
}

// core_impact_test.cpp's pair: two spheres of 10 mm approaching head-on at 0.5 m/s
// each, with a normal dashpot (zeta = 0.3); in contact near step 100, apart by 300.
TEST_F(Reference, TwoSpheresImpact) {
  const double r = 0.01, rho = 2000, kn = 5.5e6;
  const double m = rho * 4.0 / 3.0 * kPi * r * r * r;
  WorldSettings s = base_settings(kn, kPi * std::sqrt(0.5 * m / kn) / 200);
  s.normal_damping = 0.3;
  TestWorld w(s);
  const int sh = w.add_shape(make_sphere(r));
  add_free_body(w, sh, rho, Vec3(-r - 1e-6, 0, 0), Vec3(0.5, 0, 0));
  add_free_body(w, sh, rho, Vec3(r + 1e-6, 0, 0), Vec3(-0.5, 0, 0));
  const std::vector<ReferenceRecord> rec = records_at(w, {100, 300});
  check_reference("two_spheres_impact", "core_impact_test's damped head-on pair (zeta 0.3, 0.5 m/s each)", rec);
}

// core_bond_test.cpp's pair: two rounded boxes bonded face to face at their four
// corner pairs; body 1 driven obliquely (opening and sliding), body 0 free, so the
// bonds carry mode I and mode II forces and body 0 follows, vibrating.
TEST_F(Reference, BondedPair) {
  const double size = 0.01, rr = 0.001;
  WorldSettings s = base_settings(5.5e6, 1e-7);
  s.kI = s.kII = 5.5e6;
  s.q = 2;
  TestWorld w(s);
  const int box = w.add_shape(make_box(Vec3::Constant(size), rr));
  w.add_body(box, 2000, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
  w.add_body(box, 2000, Vec3(size, 0, 0), Quat::Identity(), Vec3(0.01, 0.02, -0.005), Vec3::Zero(), true);
  ASSERT_EQ(w.add_interface(0, 1, 85.0, 50.0), 0);
  const std::vector<ReferenceRecord> rec = records_at(w, {1000, 4000});
  EXPECT_EQ(w.broken_interfaces(), 0);  // still bonded: the forces are the bonds'
  check_reference("bonded_pair", "core_bond_test's box pair, body 1 driven at (0.01, 0.02, -0.005) m/s", rec);
}

// core_slope_test.cpp's box on a slope steeper than its friction angle (mu = 0.3,
// 25 degrees): it slides, with gravity, wall friction and the normal dashpot.
TEST_F(Reference, BoxSlidingOnASlope) {
  const double theta = 25 * kPi / 180;
  WorldSettings s = base_settings(5.5e6, 5e-7);
  s.gravity = Vec3(0, 0, -9.81);
  s.wall_friction = 0.3;
  s.normal_damping = 0.5;
  TestWorld w(s);
  const Vec3 size(0.02, 0.02, 0.01);
  const double r = 0.001;
  const Quat q(Eigen::AngleAxisd(theta, Vec3::UnitY()));
  const Vec3 n = q * Vec3::UnitZ();
  w.add_wall(plane_wall("slope", Vec3::Zero(), n));
  w.add_body(w.add_shape(make_box(size, r)), 2000, (0.5 * size.z()) * n, q, Vec3::Zero(), Vec3::Zero(), false);
  const std::vector<ReferenceRecord> rec = records_at(w, {2000, 8000});
  check_reference("box_on_slope", "core_slope_test's box sliding down a 25 degree slope (mu 0.3)", rec);
}

// The checkpoint tests' scene (checkpoint_scene.hpp): every kind of contact, wall,
// friction history, driven pairs, and two interface breaks (steps ~75 and ~5300).
TEST_F(Reference, CheckpointScene) {
  std::unique_ptr<TestWorld> w = make_checkpoint_scene();
  const std::vector<ReferenceRecord> rec = records_at(*w, {1000, 6000});
  EXPECT_EQ(w->broken_interfaces(), 2);
  check_reference("checkpoint_scene", "checkpoint_scene.hpp: contacts of every kind, walls, bonds, two breaks", rec);
}

}  // namespace
}  // namespace tube::phys
