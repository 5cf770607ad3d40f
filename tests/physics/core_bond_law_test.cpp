// The bond law (law/bond_law.hpp, Eqs. 2.1-2.2): the four-lane kernel that the
// bond stage runs on an interface's four bonds gives bond_force's bits, lane by
// lane, for every option (tangential dashpot, yield on the total force, q != 2)
// and for springs that are zero (first contact), tangent, or across the plane;
// and bond_force itself gives the closed-form forces of a pure opening and a
// pure slide.
#include <gtest/gtest.h>

#include <cstring>
#include <random>

#include "law/bond_law.hpp"

namespace tube {
namespace {

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0; }
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

TEST(BondLaw, FourLanesGiveTheBitsOfOneBondAtATime) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto vec = [&](double scale) { return Vec3(Vec3(u(rng), u(rng), u(rng)) * scale); };
  int mismatches = 0, cases = 0;
  for (int opt = 0; opt < 8; ++opt) {
    const BondLawParams p{5.5e6, 2.2e6, (opt & 4) ? 3.0 : 2.0, 1e-7, (opt & 1) != 0, (opt & 2) != 0};
    for (int trial = 0; trial < 3000; ++trial) {
      BondPairState s;
      s.xa = vec(0.01);
      s.xb = s.xa + vec(0.005);
      s.va = vec(0.1);
      s.vb = vec(0.1);
      s.wa = vec(50);
      s.wb = vec(50);
      s.ra = 1e-3 * (1 + 0.2 * u(rng));
      s.rsum = s.ra + 1e-3 * (1 + 0.2 * u(rng));
      s.cn = trial % 3 == 0 ? 0.0 : 2.0 * (1 + u(rng));
      s.ct = (opt & 1) ? 1.0 + u(rng) : 0.0;
      s.inv_fI = 1.0 / (30 * (1.5 + u(rng)));
      s.inv_fII = 1.0 / (10 * (1.5 + u(rng)));
      Vec3 pa[4], pb[4], fII[4], fII_ref[4], force[4], ta[4], tb[4];
      double fI[4], phi[4];
      for (int j = 0; j < 4; ++j) {
        pa[j] = s.xa + vec(0.004);
        pb[j] = pa[j] + vec(0.0025);
        const int kind = (trial + j) % 4;  // zero, random, tangent-ish, tiny
        fII[j] = kind == 0 ? Vec3(Vec3::Zero()) : kind == 3 ? vec(1e-300) : vec(20);
        fII_ref[j] = fII[j];
      }
      const Vec3 *ppa[4], *ppb[4];
      Vec3 *pf2[4], *pF[4], *pta[4], *ptb[4];
      double *pfI[4], *pphi[4];
      for (int j = 0; j < 4; ++j) {
        ppa[j] = &pa[j];
        ppb[j] = &pb[j];
        pf2[j] = &fII[j];
        pF[j] = &force[j];
        pta[j] = &ta[j];
        ptb[j] = &tb[j];
        pfI[j] = &fI[j];
        pphi[j] = &phi[j];
      }
      bond_force4(p, s, ppa, ppb, pf2, pfI, pphi, pF, pta, ptb);
      for (int j = 0; j < 4; ++j) {
        Vec3 F, TA, TB;
        double FI, PHI;
        bond_force(p, s, pa[j], pb[j], fII_ref[j], FI, PHI, F, TA, TB);
        ++cases;
        mismatches += !(same_bits(fII[j], fII_ref[j]) && same_bits(force[j], F) && same_bits(ta[j], TA) &&
                        same_bits(tb[j], TB) && same_bits(fI[j], FI) && same_bits(phi[j], PHI));
      }
    }
  }
  EXPECT_EQ(cases, 8 * 3000 * 4);
  EXPECT_EQ(mismatches, 0);
}

// Two bonded vertices, spheres of radius r, along x at their contact distance 2 r,
// pulled apart by u: f_I = -k_I u (Eq. 2.1), the force on b points back to a,
// phi = k_I u / f_I* - 1 (Eq. 2.2). Then at 2 r, b sliding along y at V for one
// dt: the spring is f_II = -k_II V dt, the yield function (k_II V dt / f_II*)^2 - 1.
TEST(BondLaw, PureOpeningAndPureSlideGiveEquation21) {
  const double r = 1e-3, kI = 5.5e6, kII = 2.2e6, fIs = 40, fIIs = 12, dt = 1e-7;
  const BondLawParams p{kI, kII, 2.0, dt, false, false};
  BondPairState s;
  s.xa = Vec3(-0.5 * r, 0, 0);
  s.va = s.vb = s.wa = s.wb = Vec3::Zero();
  s.ra = r;
  s.rsum = 2 * r;
  s.cn = s.ct = 0;
  s.inv_fI = 1 / fIs;
  s.inv_fII = 1 / fIIs;
  const double u = 2e-6;
  s.xb = Vec3(2.5 * r + u, 0, 0);
  Vec3 fII = Vec3::Zero(), F, ta, tb;
  double fI, phi;
  bond_force(p, s, Vec3(0, 0, 0), Vec3(2 * r + u, 0, 0), fII, fI, phi, F, ta, tb);
  EXPECT_NEAR(fI, -kI * u, 1e-12 * kI * u);
  EXPECT_NEAR(F.x(), -kI * u, 1e-12 * kI * u);
  EXPECT_NEAR(phi, kI * u / fIs - 1, 1e-12);
  EXPECT_LT(tb.norm(), 1e-12);
  // Slide: b moves along y at V; the bond sits at contact distance.
  const double V = 0.3;
  s.xb = Vec3(2.5 * r, 0, 0);
  s.vb = Vec3(0, V, 0);
  fII = Vec3::Zero();
  bond_force(p, s, Vec3(0, 0, 0), Vec3(2 * r, 0, 0), fII, fI, phi, F, ta, tb);
  EXPECT_EQ(fI, 0);
  EXPECT_NEAR(fII.y(), -kII * V * dt, 1e-12 * kII * V * dt);
  EXPECT_EQ(fII.x(), 0);
  EXPECT_NEAR(F.y(), -kII * V * dt, 1e-12 * kII * V * dt);
  EXPECT_NEAR(phi, std::pow(kII * V * dt / fIIs, 2) - 1, 1e-12);
}

}  // namespace
}  // namespace tube
