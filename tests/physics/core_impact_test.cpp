// Normal impacts against the closed-form solution of the linear spring-dashpot
// (DESIGN.md section 2: f_n = k_n delta + c_n d(delta)/dt, clamped at zero,
// c_n = 2 zeta sqrt(k_n m_eff)).
//
// Undamped (zeta = 0), the overlap is a half sine:
//   delta(t) = v / omega sin(omega t),  omega = sqrt(k_n / m_eff),
// so  contact duration  T_c = pi sqrt(m_eff / k_n),
//     peak force        F_max = k_n v / omega = v sqrt(m_eff k_n),
//     restitution       e = 1.
// m_eff = m/2 for two equal spheres, m for a sphere on a fixed plane.
//
// Damped with the force clamped at zero (derivation, for zeta < 1): with
// beta = zeta omega and omega_d = omega sqrt(1 - zeta^2),
//   delta(t) = v / omega_d exp(-beta t) sin(omega_d t).
// The contact force k delta + c delta' vanishes (and stays clamped at 0 while the
// overlap recedes at constant speed) when delta'/delta = -k/c = -omega/(2 zeta),
// i.e. cot(omega_d t) = (2 zeta^2 - 1)/(2 zeta sqrt(1 - zeta^2)); the root in
// (0, pi) is  theta = omega_d t_f = pi - atan2(2 zeta s, 1 - 2 zeta^2), s = sqrt(1 - zeta^2),
// where sin(theta) = 2 zeta s exactly. Then
//   delta'(t_f) = -omega/(2 zeta) delta(t_f) = -v (omega/omega_d) s exp(-beta t_f)
// and  e = exp(-beta t_f) = exp(-zeta/s * (pi - atan2(2 zeta s, 1 - 2 zeta^2))),
// the result of Schwager & Poeschel, Phys. Rev. E 75, 051304 (2007), "Coefficient of
// restitution for viscoelastic spheres: the effect of delayed recovery".
//
// Tolerances: ~1000-2000 steps per contact, so time-discretisation errors are
// O(omega dt) ~ 3e-3 at most for anything that depends on when a step falls
// relative to the contact start/end (duration: +-1 dt, checked at 2 dt), and
// O((omega dt)^2) ~ 1e-5 for the smooth parts (peak force, elastic restitution).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::kPi;
using phys::rel_err;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kR = 0.01;      // sphere radius (m)
constexpr double kRho = 2000;    // density (kg/m^3)
constexpr double kKn = 5.5e6;    // paper's k_n (N/m)

struct ImpactResult {
  std::int64_t active_steps = 0;  // steps ending with an active contact
  double peak_force = 0;          // max |contact force| on the body (N)
  double v_before = 0, v_after = 0;  // approach / separation speed (m/s)
  double dt = 0;
  std::unique_ptr<TestWorld> world;   // the world after the impact, for more checks
};

// m_eff-based time step: `steps` steps per undamped contact duration.
double dt_for(double meff, int steps) { return kPi * std::sqrt(meff / kKn) / steps; }

// Two equal spheres on the x axis, approaching at v each (relative speed 2v).
ImpactResult pair_impact(double zeta, double v, int steps_per_contact) {
  const double m = kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  WorldSettings s = phys::base_settings(kKn, dt_for(0.5 * m, steps_per_contact));
  s.normal_damping = zeta;
  ImpactResult r;
  r.world = std::make_unique<TestWorld>(s);
  World& w = *r.world;
  const int sh = w.add_shape(make_sphere(kR));
  const double gap = 2e-6;  // closes in a few steps
  const int a = phys::add_free_body(w, sh, kRho, Vec3(-kR - gap / 2, 0, 0), Vec3(v, 0, 0));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(kR + gap / 2, 0, 0), Vec3(-v, 0, 0));
  r.dt = s.dt;
  r.v_before = 2 * v;
  bool touched = false;
  for (int n = 0; n < 20 * steps_per_contact; ++n) {
    w.step();
    const bool active = w.stats().active_contacts > 0;
    if (active) {
      touched = true;
      ++r.active_steps;
      r.peak_force = std::max(r.peak_force, w.contact_force(b).norm());
      EXPECT_NEAR((w.contact_force(a) + w.contact_force(b)).norm(), 0, 1e-12 * r.peak_force);
    } else if (touched) {
      break;
    }
  }
  EXPECT_TRUE(touched);
  r.v_after = w.velocity(b).x() - w.velocity(a).x();
  return r;
}

// A sphere falling at v onto the fixed plane z = 0.
ImpactResult wall_impact(double zeta, double v, int steps_per_contact) {
  const double m = kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  WorldSettings s = phys::base_settings(kKn, dt_for(m, steps_per_contact));
  s.normal_damping = zeta;
  ImpactResult r;
  r.world = std::make_unique<TestWorld>(s);
  World& w = *r.world;
  const int sh = w.add_shape(make_sphere(kR));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(0, 0, kR + 2e-6), Vec3(0, 0, -v));
  w.add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  r.dt = s.dt;
  r.v_before = v;
  bool touched = false;
  for (int n = 0; n < 20 * steps_per_contact; ++n) {
    w.step();
    const bool active = w.stats().active_contacts > 0;
    if (active) {
      touched = true;
      ++r.active_steps;
      r.peak_force = std::max(r.peak_force, w.walls()[0].force.norm());
      // The body takes the opposite of what the wall takes.
      EXPECT_NEAR((w.walls()[0].force + w.contact_force(b)).norm(), 0,
                  1e-12 * r.peak_force);
    } else if (touched) {
      break;
    }
  }
  EXPECT_TRUE(touched);
  r.v_after = w.velocity(b).z();
  return r;
}

double clamped_restitution(double zeta) {
  const double s = std::sqrt(1 - zeta * zeta);
  return std::exp(-zeta / s * (kPi - std::atan2(2 * zeta * s, 1 - 2 * zeta * zeta)));
}

using Impact = phys::PhysicsTest;

TEST_F(Impact, HeadOnEqualSpheresUndamped) {
  const double v = 1.0;  // each; relative 2 m/s
  const ImpactResult r = pair_impact(0.0, v, 1000);
  const TestWorld* w = r.world.get();
  const double m = w->mass(0);
  const double meff = 0.5 * m;
  const double tc = kPi * std::sqrt(meff / kKn);
  const double fmax = r.v_before * std::sqrt(meff * kKn);
  const double e = r.v_after / r.v_before;
  std::printf("pair: T_c %.6e (analytic %.6e, dt %.3e) F_max %.6f (analytic %.6f) e %.8f\n",
              r.active_steps * r.dt, tc, r.dt, r.peak_force, fmax, e);
  EXPECT_NEAR(r.active_steps * r.dt, tc, 2 * r.dt);
  EXPECT_LT(rel_err(r.peak_force, fmax), 0.01);
  EXPECT_NEAR(e, 1.0, 1e-3);
  // Momentum: both bodies have equal and opposite velocities throughout.
  EXPECT_NEAR(w->velocity(0).x() + w->velocity(1).x(), 0, 1e-12);
}

TEST_F(Impact, SphereOnPlaneUndamped) {
  const double v = 1.0;
  const ImpactResult r = wall_impact(0.0, v, 1000);
  const TestWorld* w = r.world.get();
  const double m = w->mass(0);
  const double tc = kPi * std::sqrt(m / kKn);
  const double fmax = v * std::sqrt(m * kKn);
  const double e = r.v_after / r.v_before;
  std::printf("wall: T_c %.6e (analytic %.6e, dt %.3e) F_max %.6f (analytic %.6f) e %.8f\n",
              r.active_steps * r.dt, tc, r.dt, r.peak_force, fmax, e);
  EXPECT_NEAR(r.active_steps * r.dt, tc, 2 * r.dt);
  EXPECT_LT(rel_err(r.peak_force, fmax), 0.01);
  EXPECT_NEAR(e, 1.0, 1e-3);
}

// The linear law makes duration and restitution independent of the impact speed:
// same checks at 0.1 m/s and 3 m/s (peak overlap 3 v sqrt(m/k) = 1.2e-4 m < 1.2 % of R).
TEST_F(Impact, DurationIndependentOfSpeed) {
  for (double v : {0.1, 3.0}) {
    const ImpactResult r = wall_impact(0.0, v, 1000);
    const TestWorld* w = r.world.get();
    const double tc = kPi * std::sqrt(w->mass(0) / kKn);
    EXPECT_NEAR(r.active_steps * r.dt, tc, 2 * r.dt) << "v = " << v;
    EXPECT_NEAR(r.v_after / r.v_before, 1.0, 1e-3) << "v = " << v;
  }
}

// The same impact against the inside of a cylindrical wall (radius 50 mm, axis z):
// the sphere moves along x, hits the wall at normal incidence, m_eff = m.
TEST_F(Impact, SphereInsideCylinderUndamped) {
  const double m = kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  WorldSettings s = phys::base_settings(kKn, dt_for(m, 1000));
  TestWorld w(s);
  const int sh = w.add_shape(make_sphere(kR));
  const double Rc = 0.05, v = 1.0;
  const int b = phys::add_free_body(w, sh, kRho, Vec3(Rc - kR - 2e-6, 0, 0), Vec3(v, 0, 0));
  Wall cyl;
  cyl.kind = Wall::Kind::cylinder;
  cyl.name = "mould";
  cyl.point = Vec3::Zero();
  cyl.axis = Vec3::UnitZ();
  cyl.radius = Rc;
  w.add_wall(cyl);
  std::int64_t active_steps = 0;
  double peak = 0;
  bool touched = false;
  for (int n = 0; n < 20000; ++n) {
    w.step();
    if (w.stats().active_contacts > 0) {
      touched = true;
      ++active_steps;
      peak = std::max(peak, w.walls()[0].force.norm());
    } else if (touched) {
      break;
    }
  }
  ASSERT_TRUE(touched);
  const double tc = kPi * std::sqrt(m / kKn), fmax = v * std::sqrt(m * kKn);
  const double e = -w.velocity(b).x() / v;
  std::printf("cylinder: T_c %.6e (analytic %.6e) F_max %.6f (analytic %.6f) e %.8f\n",
              active_steps * s.dt, tc, peak, fmax, e);
  EXPECT_NEAR(active_steps * s.dt, tc, 2 * s.dt);
  EXPECT_LT(rel_err(peak, fmax), 0.01);
  EXPECT_NEAR(e, 1.0, 1e-3);
  EXPECT_NEAR(w.velocity(b).y(), 0, 1e-12);
}

class DampedImpact : public phys::PhysicsTest, public ::testing::WithParamInterface<double> {};

// Restitution of the clamped linear spring-dashpot, pair and wall; 0.5 %.
TEST_P(DampedImpact, RestitutionMatchesClampedSolution) {
  const double zeta = GetParam();
  const double e_an = clamped_restitution(zeta);
  const ImpactResult rp = pair_impact(zeta, 1.0, 2000);
  const double ep = rp.v_after / rp.v_before;
  const ImpactResult rw = wall_impact(zeta, 1.0, 2000);
  const double ew = rw.v_after / rw.v_before;
  std::printf("zeta %.2f: e analytic %.6f, pair %.6f, wall %.6f\n", zeta, e_an, ep, ew);
  EXPECT_LT(rel_err(ep, e_an), 0.005) << "pair, zeta = " << zeta;
  EXPECT_LT(rel_err(ew, e_an), 0.005) << "wall, zeta = " << zeta;
}

// 0.1, 0.3, 0.5: 1 - 2 zeta^2 > 0; 0.8 checks the other branch of atan2.
INSTANTIATE_TEST_SUITE_P(Zeta, DampedImpact, ::testing::Values(0.1, 0.3, 0.5, 0.8));

}  // namespace
}  // namespace tube
