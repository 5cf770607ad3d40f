// The adaptive time step (World::choose_adaptive_dt, timestep.cpp): the bound it
// takes from the active contacts against closed-form modes, and runs that use it
// against the closed-form impact (core_impact_test.cpp has the fixed-step ones).
//
// A sphere of mass m and moment I = 2/5 m R^2 resting on a plane with springs
// k_n = k_t = k at its lowest point has the modes
//   omega^2 = k / m                   (bouncing, along the normal)
//   omega^2 = k (1/m + R^2 / I) = 3.5 k / m   (rocking: tangential spring at lever R),
// so the bound must be >= 3.5 k/m; the contact point is within r = R of the
// sphere's only vertex (its centre), which the bound's spread term covers:
// (sqrt(1) + sqrt(R^2/I m))^2 k/m = (1 + sqrt(2.5))^2 k/m = 6.66 k/m.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kR = 0.01;     // sphere radius (m)
constexpr double kRho = 2000;   // density (kg/m^3)
constexpr double kK = 5.5e6;    // k_n = k_t (N/m)

std::unique_ptr<TestWorld> sphere_on_floor(double fraction, double vz, double gap) {
  WorldSettings s = phys::base_settings(kK, 1e-6);
  s.adaptive_dt_fraction = fraction;
  auto w = std::make_unique<TestWorld>(s);
  const int sh = w->add_shape(make_sphere(kR));
  phys::add_free_body(*w, sh, kRho, Vec3(0, 0, kR + gap), Vec3(0, 0, vz));
  w->add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  return w;
}

using AdaptiveStep = phys::PhysicsTest;

TEST_F(AdaptiveStep, BoundOfARestingSphereCoversBothModesAndStaysWithinTwice) {
  auto w = sphere_on_floor(0.4, 0, -1e-5);  // pressed 10 um into the floor
  w->prepare();
  ASSERT_EQ(phys::active_wall_contacts(*w), 1);
  const double m = w->mass(0);
  const double w2 = w->contact_omega2_of(true);
  EXPECT_GE(w2, 3.5 * kK / m * (1 - 1e-12));  // the rocking mode is the fastest
  EXPECT_NEAR(w2, std::pow(1 + std::sqrt(2.5), 2) * kK / m, 1e-9 * w2);
  // No contact: nothing but the one contact that is always counted.
  auto free = sphere_on_floor(0.4, 0, 0.01);
  free->prepare();
  EXPECT_EQ(free->contact_omega2_of(true), 0.0);
}

TEST_F(AdaptiveStep, StepShrinksInContactGrowsInFlightAndBounceIsElastic) {
  // Dropped at 1 m/s from 0.2 mm above the floor, no gravity, no damping: it must
  // leave at 1 m/s (the fixed-step test gets e = 1 to 1e-5 at ~1000 steps per
  // contact; here the contact gets what the bound allows).
  auto w = sphere_on_floor(0.4, -1.0, 2e-4);
  const double m = w->mass(0);
  w->prepare();
  double dt_in_contact = 0, dt_flight_max = 0;
  for (int s = 0; s < 200000 && w->time() < 5e-3; ++s) {
    const bool touching = phys::active_wall_contacts(*w) > 0;
    const double dt = w->params().dt;
    if (touching) dt_in_contact = std::max(dt_in_contact, dt);
    else dt_flight_max = std::max(dt_flight_max, dt);
    w->step();
  }
  EXPECT_GT(w->velocity(0).z(), 0);
  EXPECT_NEAR(w->velocity(0).z(), 1.0, 2e-3);
  // In flight: the allowance for one contact, 2 k (1/m + R^2/I) = 7 k/m (the
  // coupling factor 2 of a body-body contact is kept for walls too). In contact:
  // that plus the resting sphere's bound of the first test.
  const double flight = 0.4 * 2 / std::sqrt(7 * kK / m);
  const double contact = 0.4 * 2 / std::sqrt((7 + std::pow(1 + std::sqrt(2.5), 2)) * kK / m);
  EXPECT_NEAR(dt_flight_max, flight, 1e-9 * flight);
  EXPECT_NEAR(dt_in_contact, contact, 1e-9 * contact);
  EXPECT_LE(w->stats().dt_min, dt_in_contact);
}

TEST_F(AdaptiveStep, HalvingTheFractionHalvesTheStepAndKeepsTheBounce) {
  double v_after[2];
  std::int64_t steps[2];
  const double fractions[2] = {0.4, 0.2};
  for (int k = 0; k < 2; ++k) {
    auto w = sphere_on_floor(fractions[k], -1.0, 2e-4);
    while (w->time() < 5e-3) w->step();
    v_after[k] = w->velocity(0).z();
    steps[k] = w->step_count();
  }
  EXPECT_NEAR(v_after[0], v_after[1], 2e-3);
  EXPECT_NEAR(static_cast<double>(steps[1]) / static_cast<double>(steps[0]), 2.0, 0.1);
}

}  // namespace
}  // namespace tube
