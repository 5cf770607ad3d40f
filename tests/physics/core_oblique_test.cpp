// Oblique impacts in the gross-sliding regime, against the impulse relations of
// rigid-body impact with Coulomb friction (e.g. Brach, "Mechanical Impact
// Dynamics", ch. 4; Maw, Barber & Fawcett 1976 for the sliding limit).
//
// When the contact point slides in one direction for the whole contact, the
// tangential impulse is mu times the normal impulse at every instant:
//   J_n = m_eff (1 + e) v_n,   J_t = mu J_n   (e = 1 here: no damping).
// Sphere (mass m, radius R, I = 2/5 m R^2) on a fixed plane, m_eff = m:
//   v_t' = v_t - mu (1 + e) v_n,
//   omega' = R J_t / I = (5/2) mu (1 + e) v_n / R,  about n x t (right-hand rule:
//   falling along -z and moving along +x, it spins about +y).
// Sliding throughout requires the slip to keep its sign: the slip speed
// v_t - omega R drops by (1 + 5/2) mu (1 + e) v_n = 7 mu v_n over the contact,
// so v_t > 7 mu v_n; here v_t = 3 m/s >> 7 x 0.1 x 1 = 0.7 m/s. And the
// incremental spring saturates at once: it grows by k_t v_t dt per step while the
// cap grows by mu k_n v_n dt, and v_t >> mu v_n with k_t = k_n.
//
// Small corrections the checks absorb: the engine applies the contact force at
// the middle of the overlap, a lever arm R - delta/2 instead of R (delta/R < 0.4 %
// at the peak, ~0.2 % on the average), and O(omega dt) timing errors (~1e-3).
// Tolerance: 1 % on the changes of tangential velocity and spin.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::kPi;
using phys::rel_err;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kR = 0.01;
constexpr double kRho = 2000;
constexpr double kKn = 5.5e6;
constexpr double kMu = 0.1;

using Oblique = phys::PhysicsTest;

TEST_F(Oblique, SphereOnPlaneGrossSliding) {
  const double m = kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  const double tc = kPi * std::sqrt(m / kKn);
  WorldSettings s = phys::base_settings(kKn, tc / 1000);
  s.wall_friction = kMu;
  TestWorld w(s);
  const int sh = w.add_shape(make_sphere(kR));
  const double vn = 1.0, vt = 3.0;
  const int b = phys::add_free_body(w, sh, kRho, Vec3(0, 0, kR + 1e-6), Vec3(vt, 0, -vn));
  w.add_wall(phys::plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  bool touched = false;
  double max_tangential_ratio = 0;  // |F_t| / F_n over the contact, must be mu
  for (int n = 0; n < 5000; ++n) {
    w.step();
    if (w.stats().active_contacts > 0) {
      touched = true;
      const Vec3 f = w.walls()[0].force;
      if (std::abs(f.z()) > 1e-3 * m * vn * vn / kR)  // skip the near-zero ends
        max_tangential_ratio = std::max(max_tangential_ratio, std::hypot(f.x(), f.y()) / -f.z());
    } else if (touched) {
      break;
    }
  }
  ASSERT_TRUE(touched);
  const double e = 1.0;
  const double dvt_an = kMu * (1 + e) * vn;              // 0.2 m/s
  const double omega_an = 2.5 * kMu * (1 + e) * vn / kR;  // 50 rad/s about +y
  const Vec3 v1 = w.velocity(b), om1 = w.angular_velocity(b);
  std::printf("oblique wall: dv_t %.6f (analytic %.6f), omega_y %.5f (analytic %.5f), "
              "e %.6f, |F_t|/F_n max %.6f\n",
              vt - v1.x(), dvt_an, om1.y(), omega_an, v1.z() / vn, max_tangential_ratio);
  EXPECT_LT(rel_err(vt - v1.x(), dvt_an), 0.01);
  EXPECT_LT(rel_err(om1.y(), omega_an), 0.01);
  EXPECT_NEAR(v1.z() / vn, e, 1e-3);
  // Sharper: with the engine's lever arm R - delta/2 (force at the middle of the
  // overlap), Delta omega = mu/I int (R - delta/2) f_n dt, and for the half-sine
  // int delta f_n dt / int f_n dt = pi v_n / (4 omega0), omega0 = sqrt(k_n/m):
  //   omega' = omega_an (1 - pi v_n / (8 omega0 R))   (-0.153 % here); 1e-4.
  const double omega0 = std::sqrt(kKn / m);
  EXPECT_LT(rel_err(om1.y(), omega_an * (1 - kPi * vn / (8 * omega0 * kR))), 1e-4);
  // Nothing out of the plane of incidence.
  EXPECT_NEAR(v1.y(), 0, 1e-12);
  EXPECT_NEAR(om1.x(), 0, 1e-9);
  EXPECT_NEAR(om1.z(), 0, 1e-9);
  // The wall saw the friction force at the Coulomb limit (sliding): |F_t| <= mu F_n.
  EXPECT_LE(max_tangential_ratio, kMu * (1 + 1e-9));
  EXPECT_GT(max_tangential_ratio, kMu * (1 - 1e-6));
}

// Two equal spheres meeting head-on along z (relative normal speed 2 u_n), the
// lower one spinning at Omega about +y, so the slip at the contact point is
// Omega R along x with no tangential translation (the contact normal stays
// along z: a tangential sliding of the centres would turn it). With
// J_n = m_eff (1 + e) 2 u_n = 2 m u_n (m_eff = m/2, e = 1) and J_t = mu J_n:
//   lower sphere A: v_x' = -mu J_n / m = -2 mu u_n,  Delta omega_y = -R J_t / I
//   upper sphere B: v_x' = +2 mu u_n,                Delta omega_y = -R J_t / I
// (both spins drop by (5/2) mu J_n / (m R) = 5 mu u_n / R). Slip drops by
// 2 J_t/m + 2 R^2 J_t / I = 14 mu u_n = 0.7 m/s < Omega R = 3 m/s: sliding throughout.
TEST_F(Oblique, SpinningSpheresGrossSliding) {
  const double m = kRho * 4.0 / 3.0 * kPi * kR * kR * kR;
  const double tc = kPi * std::sqrt(0.5 * m / kKn);
  WorldSettings s = phys::base_settings(kKn, tc / 1000);
  s.friction = kMu;
  TestWorld w(s);
  const int sh = w.add_shape(make_sphere(kR));
  const double un = 0.5, spin = 300;  // Omega R = 3 m/s
  const int a = phys::add_free_body(w, sh, kRho, Vec3(0, 0, -kR - 1e-6), Vec3(0, 0, un),
                                    Vec3(0, spin, 0));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(0, 0, kR + 1e-6), Vec3(0, 0, -un));
  bool touched = false;
  for (int n = 0; n < 5000; ++n) {
    w.step();
    if (w.stats().active_contacts > 0) {
      touched = true;
    } else if (touched) {
      break;
    }
  }
  ASSERT_TRUE(touched);
  const double jn_over_m = 2 * un;                  // J_n / m
  const double dvx_an = kMu * jn_over_m;            // 0.1 m/s
  const double domega_an = 2.5 * kMu * jn_over_m / kR;  // 25 rad/s
  std::printf("oblique pair: v_x A %.6f B %.6f (analytic -/+ %.6f), d omega_y A %.5f B %.5f "
              "(analytic -%.5f), e %.6f\n",
              w.velocity(a).x(), w.velocity(b).x(), dvx_an, w.angular_velocity(a).y() - spin,
              w.angular_velocity(b).y(), domega_an,
              (w.velocity(b).z() - w.velocity(a).z()) / (2 * un));
  EXPECT_LT(rel_err(-w.velocity(a).x(), dvx_an), 0.01);
  EXPECT_LT(rel_err(w.velocity(b).x(), dvx_an), 0.01);
  EXPECT_LT(rel_err(spin - w.angular_velocity(a).y(), domega_an), 0.01);
  EXPECT_LT(rel_err(-w.angular_velocity(b).y(), domega_an), 0.01);
  EXPECT_NEAR((w.velocity(b).z() - w.velocity(a).z()) / (2 * un), 1.0, 1e-3);
  // Linear momentum is exactly shared (action = reaction, summed per contact).
  EXPECT_NEAR((w.velocity(a) + w.velocity(b)).norm(), 0, 1e-12);
  // Angular momentum about the common centre of mass (origin, by symmetry) is
  // conserved: L = sum I omega + m x cross v.
  auto total_l = [&] {
    Vec3 l = Vec3::Zero();
    for (int k : {a, b}) l += w.angular_momentum(k) + w.mass(k) * w.position(k).cross(w.velocity(k));
    return l;
  };
  const double l0 = 0.4 * m * kR * kR * spin;
  EXPECT_LT((total_l() - Vec3(0, l0, 0)).norm(), 1e-9 * l0);
}

}  // namespace
}  // namespace tube
