// Bond law of a glued interface (paper section 2.1, Eqs. 2.1 and 2.2; DESIGN.md
// section 2): one bond between a vertex of body a and a vertex of body b, two
// spheres of radii r_a and r_b. Pure functions: kinematics, parameters and the
// mode-II spring in; forces, torques, the new spring and the yield function out.
// bond_force4 evaluates the four bonds of an interface as the lanes of one kernel,
// lane j the same operations in the same order as bond_force (so the same bits;
// the build has -ffp-contract=off, and Eigen's 3-vector sums are spelled as it
// evaluates them, (x + y) + z). tests/physics/core_bond_law_test.cpp checks it.
#pragma once

#include <cmath>

#include "core/lanes.hpp"
#include "core/types.hpp"
#include "law/spring.hpp"

namespace tube {

struct BondLawParams {
  double kI, kII;    // mode-I and mode-II stiffnesses (N/m)
  double q;          // Eq. 2.2's exponent (-)
  double dt;         // spring time step (s)
  bool damp_t;       // a dashpot on the sliding velocity too
  bool yield_total;  // Eq. 2.2 of the total forces (dashpots included), not the elastic ones
};

// What the bonds of one interface share: its two bodies' kinematics and its
// dashpots and yield forces.
struct BondPairState {
  Vec3 xa, xb, va, vb, wa, wb;  // centres (m), velocities (m/s), angular velocities (rad/s)
  double ra, rsum;              // r_a and r_a + r_b (m)
  double cn, ct;                // dashpots on the opening and sliding velocities (N s/m)
  double inv_fI, inv_fII;       // 1 / f_I*, 1 / f_II* (1/N)
};

// pa, pb: the bonded vertices' world positions (m). fII: the mode-II spring, the
// tangential force on b (N), carried into the current plane and advanced. fI: the
// mode-I spring force, > 0 in compression (N). phi: Eq. 2.2's yield function (NaN
// counts as failed). force: the total force on b (N); ta, tb: the torques on a and
// b about their centres (N m).
inline void bond_force(const BondLawParams& p, const BondPairState& s, const Vec3& pa, const Vec3& pb,
                       Vec3& fII, double& fI, double& phi, Vec3& force, Vec3& ta, Vec3& tb) {
  const Vec3 d = pb - pa;
  const double dist = d.norm();
  const Vec3 n = d * (1.0 / dist);     // dist > 0: a zero distance makes it non-finite
  const double delta_I = s.rsum - dist;  // m, > 0 in compression
  // Contact point: middle of the gap (or overlap) between the two spheres.
  const Vec3 pc = pa + (s.ra - 0.5 * delta_I) * n;
  const Vec3 aa = pc - s.xa, ab = pc - s.xb;
  const Vec3 vrel = (s.vb + s.wb.cross(ab)) - (s.va + s.wa.cross(aa));
  const double vn = vrel.dot(n);
  fI = p.kI * delta_I;  // Eq. 2.1, mode I (N)
  // Eq. 2.1, mode II: carry the spring into the current plane (law/spring.hpp),
  // keep its magnitude, add the increment of the sliding displacement.
  carry_into_plane(fII, n);
  const Vec3 vt = vrel - vn * n;
  fII -= (p.kII * p.dt) * vt;
  const double f_I = fI - s.cn * vn;  // with its dashpot (N, > 0 in compression)
  const Vec3 f_II = p.damp_t ? Vec3(fII - s.ct * vt) : fII;
  force = f_I * n + f_II;  // on body b (N)
  // Eq. 2.2: the yield function, of the elastic forces (Eq. 2.1) or, with
  // yield_total, of the total ones.
  const double s2 = (p.yield_total ? f_II : fII).squaredNorm() * (s.inv_fII * s.inv_fII);
  phi = -(p.yield_total ? f_I : fI) * s.inv_fI + (p.q == 2 ? s2 : std::pow(s2, 0.5 * p.q)) - 1;
  ta = aa.cross(-force);
  tb = ab.cross(force);
}

// The four bonds k = 0..3 of one interface at once: bond_force(p, s, *pa[k], ...)
// lane by lane, the same bits.
inline void bond_force4(const BondLawParams& p, const BondPairState& s, const Vec3* const pa[4],
                        const Vec3* const pb[4], Vec3* const fII[4], double* const fI[4],
                        double* const phi[4], Vec3* const force[4], Vec3* const ta[4], Vec3* const tb[4]) {
  using lanes::D4;
  using lanes::splat;
  struct V {
    D4 x, y, z;
  };
  auto gather = [](const Vec3* const v[4]) {
    return V{D4{(*v[0])[0], (*v[1])[0], (*v[2])[0], (*v[3])[0]},
             D4{(*v[0])[1], (*v[1])[1], (*v[2])[1], (*v[3])[1]},
             D4{(*v[0])[2], (*v[1])[2], (*v[2])[2], (*v[3])[2]}};
  };
  auto bcast = [](const Vec3& v) { return V{splat(v[0]), splat(v[1]), splat(v[2])}; };
  auto sub = [](const V& a, const V& b) { return V{a.x - b.x, a.y - b.y, a.z - b.z}; };
  auto add = [](const V& a, const V& b) { return V{a.x + b.x, a.y + b.y, a.z + b.z}; };
  auto scale = [](D4 c, const V& a) { return V{c * a.x, c * a.y, c * a.z}; };
  auto dot = [](const V& a, const V& b) { return (a.x * b.x + a.y * b.y) + a.z * b.z; };
  auto cross = [](const V& a, const V& b) {
    return V{a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
  };
  auto store = [](const V& a, Vec3* const out[4]) {
    for (int j = 0; j < 4; ++j) *out[j] = Vec3(a.x[j], a.y[j], a.z[j]);
  };
  const V va_ = gather(pa), vb_ = gather(pb);
  const V d = sub(vb_, va_);
  const D4 dist = lanes::sqrt(dot(d, d));
  const V n = scale(1.0 / dist, d);
  const D4 delta_I = s.rsum - dist;
  const V pc = add(va_, scale(s.ra - 0.5 * delta_I, n));
  const V aa = sub(pc, bcast(s.xa)), ab = sub(pc, bcast(s.xb));
  const V vrel = sub(add(bcast(s.vb), cross(bcast(s.wb), ab)), add(bcast(s.va), cross(bcast(s.wa), aa)));
  const D4 vn = dot(vrel, n);
  const D4 fI_ = p.kI * delta_I;
  V f2 = gather(fII);
  const D4 f2_old = dot(f2, f2);
  {
    const D4 fn = dot(f2, n);
    const V proj = sub(f2, scale(fn, n));
    const D4 f2_new = dot(proj, proj);
    const V scaled = scale(lanes::sqrt(f2_old / f2_new), proj);
    const auto moved = f2_old > 0, rescaled = moved & (f2_new > 0);
    f2 = V{lanes::select(rescaled, scaled.x, lanes::select(moved, proj.x, f2.x)),
           lanes::select(rescaled, scaled.y, lanes::select(moved, proj.y, f2.y)),
           lanes::select(rescaled, scaled.z, lanes::select(moved, proj.z, f2.z))};
  }
  const V vt = sub(vrel, scale(vn, n));
  f2 = sub(f2, scale(splat(p.kII * p.dt), vt));
  const D4 f_I = fI_ - s.cn * vn;
  const V f_II = p.damp_t ? sub(f2, scale(splat(s.ct), vt)) : f2;
  const V F = add(scale(f_I, n), f_II);
  const V& fy = p.yield_total ? f_II : f2;
  const D4 s2 = dot(fy, fy) * splat(s.inv_fII * s.inv_fII);
  D4 pw = s2;
  if (p.q != 2)
    for (int j = 0; j < 4; ++j) pw[j] = std::pow(s2[j], 0.5 * p.q);
  const D4 ph = (-(p.yield_total ? f_I : fI_) * s.inv_fI + pw) - 1;
  const V negF{-F.x, -F.y, -F.z};
  store(f2, fII);
  store(F, force);
  store(cross(aa, negF), ta);
  store(cross(ab, F), tb);
  for (int j = 0; j < 4; ++j) {
    *fI[j] = fI_[j];
    *phi[j] = ph[j];
  }
}

}  // namespace tube
