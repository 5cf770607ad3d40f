// The stability estimate World::critical_time_step() (engine/world/timestep.cpp).
//
// Velocity Verlet applied to x'' = -omega^2 x is stable iff omega dt < 2. For one
// contact between two free bodies the highest frequency is at least the one of
// the normal spring on the reduced mass, omega = sqrt(k / m_eff), so any valid
// estimate must satisfy dt_crit <= 2 / sqrt(k / m_eff) (rotation and further
// contacts can only raise omega_max). The estimate is built before any contact
// exists, from every stiffness that could act, so it is conservative; the check
// that it is not merely small is a stiff, dense scene run at 0.9x the estimate,
// which must stay finite, free of excessive overlaps, and energy-bounded.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::total_energy;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kRho = 2000;

using Timestep = phys::PhysicsTest;

TEST_F(Timestep, EstimateIsPositiveAndFinite) {
  auto estimate = [](const WorldSettings& s) {
    TestWorld w(s);
    w.add_body(w.add_shape(make_sphere(0.01)), kRho, Vec3::Zero(), Quat::Identity(),
               Vec3::Zero(), Vec3::Zero(), false);
    w.add_body(w.add_shape(make_box(Vec3(0.01, 0.02, 0.03), 0.001)), kRho, Vec3(0.1, 0, 0),
               Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
    w.add_body(w.add_shape(make_shell_sector(ShellGeometry{})), kRho, Vec3(0.2, 0, 0),
               Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
    return w.critical_time_step();
  };
  WorldSettings s;
  const double dt = estimate(s);
  std::printf("estimate for sphere + box + shell sector (paper k_n): %.4e s\n", dt);
  EXPECT_GT(dt, 0);
  EXPECT_TRUE(std::isfinite(dt));
  // Stiffer contacts, smaller step: omega_max ~ sqrt(k), so dt ~ 1/sqrt(k).
  s.kn *= 4;
  s.kt *= 4;
  EXPECT_NEAR(estimate(s), 0.5 * dt, 1e-12 * dt);
}

TEST_F(Timestep, EstimateBelowTwoSphereVerletLimit) {
  for (double kn : {5.5e4, 5.5e6}) {
    for (double r2 : {0.01, 0.003}) {  // equal and unequal spheres
      WorldSettings s;
      s.kn = s.kt = kn;
      TestWorld w(s);
      const int a = w.add_body(w.add_shape(make_sphere(0.01)), kRho, Vec3::Zero(),
                               Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
      const int b = w.add_body(w.add_shape(make_sphere(r2)), kRho, Vec3(0.01 + r2, 0, 0),
                               Quat::Identity(), Vec3::Zero(), Vec3::Zero(), false);
      const double meff = w.mass(a) * w.mass(b) / (w.mass(a) + w.mass(b));
      const double limit = 2 / std::sqrt(kn / meff);
      const double dt = w.critical_time_step();
      std::printf("two spheres (R2 = %g, k = %g): estimate %.4e s, pair Verlet limit %.4e s "
                  "(ratio %.3f)\n",
                  r2, kn, dt, limit, dt / limit);
      EXPECT_GT(dt, 0);
      EXPECT_LE(dt, limit);
    }
  }
}

// Stiff (paper k_n = k_t = 5.5e6), undamped, dense: a column of 8 spheres and a
// crossed ("Jenga") column of 8 rounded boxes (edge-edge contacts), both resting
// on a floor, plus a 3 x 3 raft of boxes face-down on it, all starting exactly
// touching (zero overlap) at rest under gravity. At 0.9x the estimate the run
// must stay clean; an unstable mode would grow exponentially and show as an
// excessive overlap or a non-finite state, and as energy out of nowhere: E may
// exceed E0 only by the bounded Verlet oscillation, which stays below the peak
// elastic energy of the scene.
void dense_stack_run(double zeta) {
  WorldSettings s;
  s.gravity = Vec3(0, 0, -9.81);
  s.normal_damping = zeta;
  TestWorld w(s);
  w.add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  const double R = 0.005;
  const int sph = w.add_shape(make_sphere(R));
  for (int k = 0; k < 8; ++k) phys::add_free_body(w, sph, kRho, Vec3(-0.05, 0, R + 2 * R * k));
  const double r = 0.001;
  const Vec3 size(0.03, 0.01, 0.01);
  const int box = w.add_shape(make_box(size, r));
  const Quat turn(Eigen::AngleAxisd(0.5 * phys::kPi, Vec3::UnitZ()));
  for (int k = 0; k < 8; ++k)
    phys::add_free_body(w, box, kRho, Vec3(0, 0, 0.5 * size.z() + size.z() * k), Vec3::Zero(),
                        Vec3::Zero(), k % 2 ? turn : Quat::Identity());
  const int small = w.add_shape(make_box(Vec3(0.01, 0.01, 0.004), 0.0005));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      phys::add_free_body(w, small, kRho, Vec3(0.05 + 0.0102 * i, 0.0102 * j, 0.002));
  ASSERT_TRUE(w.initial_overlaps(1e-9).empty());
  const double est = w.critical_time_step();
  w.set_dt(0.9 * est);
  const double e0 = total_energy(w);
  double max_gain = 0, max_elastic = 0;
  const int steps = 20000;
  for (int n = 0; n < steps; ++n) {
    w.step();
    max_gain = std::max(max_gain, total_energy(w) - e0);
    max_elastic = std::max(max_elastic, w.elastic_energy());
    if (w.diagnostics().any()) break;
  }
  std::printf("dense stack (zeta %.1f): dt = 0.9 x %.4e s, %d steps, %lld contacts, max E gain "
              "%.3e J, max elastic %.3e J\n",
              zeta, est, steps, static_cast<long long>(w.stats().active_contacts), max_gain,
              max_elastic);
  EXPECT_GT(w.stats().active_contacts, 40);
  EXPECT_LT(max_gain, max_elastic);
  for (int b = 0; b < w.body_count(); ++b) EXPECT_LT(w.velocity(b).norm(), 0.1) << "body " << b;
}

// The step parameters (StepParams) are set in one checked place: a bad value is
// refused by name and changes nothing; a world whose time step has not been
// chosen (a builder passes 0 until its estimate) refuses to step.
TEST_F(Timestep, StepParamsAreCheckedAndAWorldWithoutATimeStepDoesNotStep) {
  WorldSettings s;
  s.dt = 0;
  s.friction = 0.4;
  TestWorld w(s);
  w.add_body(w.add_shape(make_sphere(0.01)), kRho, Vec3::Zero(), Quat::Identity(),
             Vec3::Zero(), Vec3::Zero(), false);
  EXPECT_EQ(w.params().dt, 0.0);
  EXPECT_EQ(w.params().friction, 0.4);
  try {
    w.step();
    FAIL() << "stepped with no time step";
  } catch (const std::logic_error& e) {
    EXPECT_NE(std::string(e.what()).find("no time step chosen"), std::string::npos) << e.what();
  }
  auto refused = [&](StepParams p, const char* what) {
    const StepParams before = w.params();
    try {
      w.set_params(p);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
    EXPECT_EQ(w.params().friction, before.friction);
    EXPECT_EQ(w.params().dt, before.dt);
  };
  StepParams p = w.params();
  p.friction = -0.1;
  refused(p, "friction must be >= 0");
  p = w.params();
  p.wall_friction = std::numeric_limits<double>::quiet_NaN();
  refused(p, "wall friction must be >= 0");
  p = w.params();
  p.dt = -1e-6;
  refused(p, "time step must be >= 0");
  p = w.params();
  p.adaptive_dt_fraction = 1.5;
  refused(p, "adaptive time-step fraction");
  EXPECT_THROW(w.set_dt(0.0), std::invalid_argument);
  EXPECT_THROW(w.set_dt(std::numeric_limits<double>::infinity()), std::invalid_argument);
  w.set_dt(1e-6);
  w.step();
  EXPECT_EQ(w.step_count(), 1);
  // The settings keep the values the world was built with.
  EXPECT_EQ(w.settings().dt, 0.0);
}

TEST_F(Timestep, DenseStackStableAtNinetyPercentUndamped) { dense_stack_run(0.0); }

// The normal dashpot lowers the Verlet limit for a damped oscillator to
// 2 (sqrt(1 + zeta^2) - zeta) / omega (0.62 x at zeta = 0.5); the estimate must
// still hold with the damping the paper's runs use.
TEST_F(Timestep, DenseStackStableAtNinetyPercentDamped) { dense_stack_run(0.5); }

}  // namespace
}  // namespace tube
