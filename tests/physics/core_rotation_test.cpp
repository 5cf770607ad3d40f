// Torque-free rotation of an asymmetric rigid body (a rounded box with three
// different sides; no gravity, no walls, no contacts).
//
// 1. Conservation. The world angular momentum L only changes by torque kicks, and
//    the free rotation (world/rotation.hpp) holds L fixed, so L must be conserved
//    to round-off (checked at 1e-12 relative). The splitting is symplectic, so the
//    kinetic energy T = sum_k L_k^2 / (2 I_k) (body frame) has a bounded O(h^2)
//    error with no drift: checked at 1e-4 relative over ~30 rotations.
//
// 2. Dzhanibekov (tennis-racket) flips. With I1 < I2 < I3, energy E and |L| = L,
//    Euler's equations are solved by Jacobi elliptic functions (Landau & Lifshitz,
//    Mechanics, section 37). For L^2 > 2 E I2:
//      omega_2 = sqrt((2 E I3 - L^2) / (I2 (I3 - I2))) sn(tau, k),
//      tau = t sqrt((I3 - I2)(L^2 - 2 E I1) / (I1 I2 I3)),
//      k^2 = (I2 - I1)(2 E I3 - L^2) / ((I3 - I2)(L^2 - 2 E I1)),
//    and for L^2 < 2 E I2 the same with the indices 1 and 3 exchanged (omega_2
//    still goes as sn). sn has period 4 K(k) and zero crossings 2 K(k) apart, so
//    the body-frame omega_2 changes sign every
//      T/2 = 2 K(k) / sqrt(...),      K = std::comp_ellint_1(k)  (takes k, not k^2).
//    Spinning mostly about the intermediate axis (perturbation 1 %), k is close to
//    1 and the sign changes are the flips. Measured from the zero crossings of
//    omega_2 (linear interpolation between steps), averaged over the run; 1 %.
//    Sensitivity: near the separatrix T ~ log(1/(1 - k^2)), and 1 - k^2 ~ 1e-4 here,
//    so the energy error of the scheme (O((omega h)^2) ~ 1e-6 at omega h = 4e-3)
//    moves T by ~1e-3 at most.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numeric>
#include <random>
#include <vector>

#include "physics_util.hpp"
#include "world/rotation.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::rel_err;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

struct FreeBox {
  TestWorld w;
  int b = 0;
  std::array<int, 3> axis{};  // body-frame indices of I1 < I2 < I3
  Vec3 I;                     // principal moments (body-frame order)
  explicit FreeBox(double dt) : w(phys::base_settings(5.5e6, dt)) {}
  // omega_p: angular velocity components on the principal axes (I1, I2, I3).
  void add(const Vec3& omega_p) {
    Shape s = make_box(Vec3(0.01, 0.02, 0.04), 0.001);
    const Vec3 moments = s.principal_inertia;
    // The body (principal) frame is local_to_body applied to the shape's frame:
    // orienting the body with local_to_body makes the principal frame the world's.
    const Quat orient = s.local_to_body;
    const int sh = w.add_shape(std::move(s));
    std::array<int, 3> idx{0, 1, 2};
    std::sort(idx.begin(), idx.end(), [&](int a, int c) { return moments[a] < moments[c]; });
    axis = idx;
    Vec3 omega_b = Vec3::Zero();
    for (int k = 0; k < 3; ++k) omega_b[axis[k]] = omega_p[k];
    b = w.add_body(sh, 2000, Vec3::Zero(), orient, Vec3::Zero(), omega_b, false);
    I = w.principal_inertia(b);
  }
  // Body-frame angular velocity component on principal axis k (0: I1, 1: I2, 2: I3).
  double omega_body(int k) const {
    const Mat3 R = w.body_orientation(b).toRotationMatrix();
    return (R.transpose() * w.angular_velocity(b))[axis[k]];
  }
};

using Rotation = phys::PhysicsTest;

TEST_F(Rotation, FreeBodyConservesAngularMomentumAndEnergy) {
  const double dt = 5e-4;  // omega h ~ 3e-3
  FreeBox fb(dt);
  // A generic spin: far from every axis, ~6 rad/s.
  fb.add(Vec3(3.0, -4.0, 2.5));
  ASSERT_LT((fb.w.body_orientation(fb.b).toRotationMatrix() - Mat3::Identity()).norm(), 1e-12);
  const Vec3 L0 = fb.w.angular_momentum(fb.b);
  const double T0 = fb.w.kinetic_energy();
  const double omega = fb.w.angular_velocity(fb.b).norm();
  // ~30 rotations: 30 * 2 pi / omega.
  const int steps = static_cast<int>(30 * 2 * phys::kPi / omega / dt);
  double max_dl = 0, max_dt = 0;
  for (int n = 0; n < steps; ++n) {
    fb.w.step();
    max_dl = std::max(max_dl, (fb.w.angular_momentum(fb.b) - L0).norm() / L0.norm());
    max_dt = std::max(max_dt, std::abs(fb.w.kinetic_energy() - T0) / T0);
  }
  // L recomputed from omega and the orientation (not the stored L): the state is
  // consistent, L = R I R^T omega.
  const Mat3 R = fb.w.body_orientation(fb.b).toRotationMatrix();
  const Vec3 L_from_omega = R * fb.I.asDiagonal() * (R.transpose() * fb.w.angular_velocity(fb.b));
  std::printf("free rotation: %d steps (omega h = %.1e), max |dL|/L %.2e, max |dT|/T %.2e, "
              "|L(omega) - L0|/L0 %.2e\n",
              steps, omega * dt, max_dl, max_dt, (L_from_omega - L0).norm() / L0.norm());
  EXPECT_LT(max_dl, 1e-12);
  EXPECT_LT((L_from_omega - L0).norm() / L0.norm(), 1e-12);
  EXPECT_LT(max_dt, 1e-4);
  EXPECT_DOUBLE_EQ(fb.w.position(fb.b).norm(), 0.0);
}

// Half period of omega_2 (time between its zero crossings) from L, E, I1 < I2 < I3.
double dzhanibekov_half_period(double I1, double I2, double I3, double L2, double E) {
  double rate2, k2;
  if (L2 > 2 * E * I2) {
    rate2 = (I3 - I2) * (L2 - 2 * E * I1) / (I1 * I2 * I3);
    k2 = (I2 - I1) * (2 * E * I3 - L2) / ((I3 - I2) * (L2 - 2 * E * I1));
  } else {
    rate2 = (I2 - I1) * (2 * E * I3 - L2) / (I1 * I2 * I3);
    k2 = (I3 - I2) * (L2 - 2 * E * I1) / ((I2 - I1) * (2 * E * I3 - L2));
  }
  return 2 * std::comp_ellint_1(std::sqrt(k2)) / std::sqrt(rate2);
}

void check_flips(const Vec3& omega_p, double dt) {
  FreeBox fb(dt);
  fb.add(omega_p);
  const double I1 = fb.I[fb.axis[0]], I2 = fb.I[fb.axis[1]], I3 = fb.I[fb.axis[2]];
  const double E = fb.w.kinetic_energy();
  const double L2 = fb.w.angular_momentum(fb.b).squaredNorm();
  const double half = dzhanibekov_half_period(I1, I2, I3, L2, E);
  // Six flips.
  const int steps = static_cast<int>(6.5 * half / dt);
  std::vector<double> crossings;
  double prev = fb.omega_body(1);
  for (int n = 1; n <= steps; ++n) {
    fb.w.step();
    const double cur = fb.omega_body(1);
    if ((prev < 0) != (cur < 0)) crossings.push_back((n - 1 + prev / (prev - cur)) * dt);
    prev = cur;
  }
  ASSERT_GE(crossings.size(), 5u);
  const double measured =
      (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
  std::printf("Dzhanibekov (L^2 %s 2 E I2): %zu flips, half period %.6f s (analytic %.6f s), "
              "rel %.2e\n",
              L2 > 2 * E * I2 ? ">" : "<", crossings.size(), measured, half,
              rel_err(measured, half));
  EXPECT_LT(rel_err(measured, half), 0.01);
  // Between flips omega_2 swings to about -/+ its initial value.
}

// Perturbation on the I3 axis: L^2 > 2 E I2 (omega_3 goes as dn, never vanishes).
TEST_F(Rotation, DzhanibekovFlipPeriodAboveSeparatrix) { check_flips(Vec3(0, 10.0, 0.1), 4e-4); }

// Perturbation on the I1 axis: L^2 < 2 E I2 (omega_1 goes as dn).
TEST_F(Rotation, DzhanibekovFlipPeriodBelowSeparatrix) { check_flips(Vec3(0.1, 10.0, 0), 4e-4); }

// The four-lane free rotation (the drift stage's) gives free_rotation's bits, lane
// by lane: random orientations, momenta and inertias, turns from 1e-9 to 3 rad a
// sub-flow (the Taylor branch, the sin/cos branch, and lanes of both at once), and
// zero momenta.
TEST(RotationLanes, FourLanesGiveTheBitsOfOneBodyAtATime) {
  std::mt19937_64 rng(20261225);
  std::uniform_real_distribution<double> u(-1, 1), e(-9, 0.5);
  auto bits_equal = [](const Quat& a, const Quat& b) {
    for (int k = 0; k < 4; ++k)
      if (std::memcmp(&a.coeffs()[k], &b.coeffs()[k], sizeof(double)) != 0) return false;
    return true;
  };
  int large = 0, mismatches = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    Quat q[4], ref[4];
    Vec3 L[4], I[4];
    const double h = std::pow(10.0, -3 - 4 * (0.5 + 0.5 * u(rng)));  // 1e-7 .. 1e-3 s
    for (int j = 0; j < 4; ++j) {
      q[j] = Quat(u(rng), u(rng), u(rng), u(rng)).normalized();
      I[j] = Vec3(1 + 0.5 * u(rng), 1 + 0.5 * u(rng), 1 + 0.5 * u(rng)) * 1e-9;
      // |L| h / I from 1e-9 to ~3 rad.
      const Vec3 dir(u(rng), u(rng), u(rng));
      L[j] = (trial % 97 == 0 && j == 1) ? Vec3::Zero() : Vec3(dir * (std::pow(10.0, e(rng)) * 1e-9 / h));
      ref[j] = free_rotation(q[j], L[j], I[j], h);
      if ((L[j].cwiseQuotient(I[j]) * h).cwiseAbs().maxCoeff() > 2e-3) ++large;
    }
    Quat* qp[4] = {&q[0], &q[1], &q[2], &q[3]};
    const Vec3* Lp[4] = {&L[0], &L[1], &L[2], &L[3]};
    const Vec3* Ip[4] = {&I[0], &I[1], &I[2], &I[3]};
    free_rotation4(qp, Lp, Ip, h);
    for (int j = 0; j < 4; ++j) mismatches += !bits_equal(q[j], ref[j]);
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(large, 5000);  // the sin/cos branch was taken often
}

}  // namespace
}  // namespace tube
