// Orientation updates of rigid bodies.
#pragma once

#include <cmath>

#include "core/types.hpp"

namespace tube {

// Rotation of a body (principal frame -> world quaternion q) that is free over a
// time h with the world angular momentum L held fixed, by the symmetric splitting
// of the rigid-rotor Hamiltonian T = sum_k L_k^2 / (2 I_k) into its three
// principal-axis parts (Dullweber, Leimkuhler & McLachlan 1997; the NO_SQUISH
// scheme of Miller et al. 2002): x(h/2) y(h/2) z(h) y(h/2) x(h/2). Each sub-flow is
// an exact rotation about one body axis, so the world angular momentum is
// conserved exactly and |L| to round-off; the scheme is symplectic and
// time-reversible, so the energy error stays bounded (O(h^2), no drift).
// I: principal moments (kg m^2); L in kg m^2/s; h in s.
inline Quat free_rotation(const Quat& q, const Vec3& L, const Vec3& I, double h) {
  Vec3 Lb = q.conjugate() * L;  // body frame
  Quat r = q;
  auto sub = [&](int k, double hk) {
    const double phi = hk * Lb[k] / I[k];
    const double x = 0.5 * phi;
    double c, s;
    if (std::abs(x) < 1e-3) {
      // Small turns (the usual case: |w| dt ~ 1e-5): Taylor series, exact to
      // round-off here (the first dropped terms are x^7/5040 and x^8/40320).
      const double x2 = x * x;
      s = x * (1 - x2 / 6 * (1 - x2 / 20));
      c = 1 - x2 / 2 * (1 - x2 / 12 * (1 - x2 / 30));
    } else {
      c = std::cos(x);
      s = std::sin(x);
    }
    // cos and sin of the full angle from the half angle's (one sincos a sub-flow).
    const double cp = c * c - s * s, sp = 2 * s * c;
    // r <- r * (c, s e_k): rotate the body by phi about its own axis k.
    Quat e(c, 0, 0, 0);
    e.vec()[k] = s;
    r = r * e;
    // The fixed world vector seen from the rotated body turns by -phi about k.
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const double la = Lb[a], lb = Lb[b];
    Lb[a] = cp * la + sp * lb;
    Lb[b] = -sp * la + cp * lb;
  };
  sub(0, 0.5 * h);
  sub(1, 0.5 * h);
  sub(2, h);
  sub(1, 0.5 * h);
  sub(0, 0.5 * h);
  return r.normalized();
}

// Orientation after turning at a constant world angular velocity w for a time h
// (driven bodies): q <- exp(h w) q.
inline Quat rotate_world(const Quat& q, const Vec3& w, double h) {
  const double angle = w.norm() * h;
  if (angle == 0) return q;
  const Quat dq(Eigen::AngleAxisd(angle, w.normalized()));
  return (dq * q).normalized();
}

}  // namespace tube
