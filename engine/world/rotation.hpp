// Orientation updates of rigid bodies.
#pragma once

#include <cmath>

#include "core/lanes.hpp"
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

// free_rotation of four bodies at once, lane j the same IEEE operations in the
// same order as free_rotation(q[j], L[j], I[j], h) (so the same bits: the build
// has -ffp-contract=off, and each lane's sum is spelled as Eigen evaluates it:
// its SIMD quaternion product (Geometry_SIMD.h), its _transformVector, and the
// pairwise reduction of a 4-vector's squared norm). Four lanes fill one 256-bit
// register; the divisions, the dependent chain of five sub-flows and the
// normalisation then run four bodies per instruction. q is updated in place.
// tests/physics/core_rotation_test.cpp checks the bits against free_rotation.
inline void free_rotation4(Quat* const q[4], const Vec3* const L[4], const Vec3* const I[4], double h) {
  using lanes::D4;
  using lanes::splat;
  const D4 qx{q[0]->x(), q[1]->x(), q[2]->x(), q[3]->x()};
  const D4 qy{q[0]->y(), q[1]->y(), q[2]->y(), q[3]->y()};
  const D4 qz{q[0]->z(), q[1]->z(), q[2]->z(), q[3]->z()};
  const D4 qw{q[0]->w(), q[1]->w(), q[2]->w(), q[3]->w()};
  D4 l[3], in[3];
  for (int k = 0; k < 3; ++k) {
    l[k] = D4{(*L[0])[k], (*L[1])[k], (*L[2])[k], (*L[3])[k]};
    in[k] = D4{(*I[0])[k], (*I[1])[k], (*I[2])[k], (*I[3])[k]};
  }
  // Lb = conj(q) * L: v + w uv + u x uv with u = -q.vec, uv = 2 (u x v).
  D4 Lb[3];
  {
    const D4 ux = -qx, uy = -qy, uz = -qz;
    D4 uv0 = uy * l[2] - uz * l[1], uv1 = uz * l[0] - ux * l[2], uv2 = ux * l[1] - uy * l[0];
    uv0 += uv0;
    uv1 += uv1;
    uv2 += uv2;
    const D4 c0 = uy * uv2 - uz * uv1, c1 = uz * uv0 - ux * uv2, c2 = ux * uv1 - uy * uv0;
    Lb[0] = (l[0] + qw * uv0) + c0;
    Lb[1] = (l[1] + qw * uv1) + c1;
    Lb[2] = (l[2] + qw * uv2) + c2;
  }
  D4 rx = qx, ry = qy, rz = qz, rw = qw;
  const D4 zero = splat(0.0);
  auto sub = [&](int k, double hk) {
    const D4 phi = (splat(hk) * Lb[k]) / in[k];
    const D4 x = 0.5 * phi;
    const D4 x2 = x * x;
    D4 s = x * (1 - x2 / 6 * (1 - x2 / 20));
    D4 c = 1 - x2 / 2 * (1 - x2 / 12 * (1 - x2 / 30));
    const D4 ax = lanes::abs(x);
    for (int j = 0; j < 4; ++j)
      if (!(ax[j] < 1e-3)) {
        c[j] = std::cos(x[j]);
        s[j] = std::sin(x[j]);
      }
    const D4 cp = c * c - s * s, sp = 2 * s * c;
    // r <- r * e, e = (c, s e_k), as Eigen's SIMD product spells it.
    const D4 bx = k == 0 ? s : zero, by = k == 1 ? s : zero, bz = k == 2 ? s : zero, bw = c;
    const D4 nx = (rw * bx + ry * bz) - (rz * by - rx * bw);
    const D4 ny = (rw * by + ry * bw) + (rz * bx - rx * bz);
    const D4 nz = (rw * bz - ry * bx) + (rz * bw + rx * by);
    const D4 nw = (rw * bw - ry * by) - (rz * bz + rx * bx);
    rx = nx;
    ry = ny;
    rz = nz;
    rw = nw;
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    const D4 la = Lb[a], lb = Lb[b];
    Lb[a] = cp * la + sp * lb;
    Lb[b] = -sp * la + cp * lb;
  };
  sub(0, 0.5 * h);
  sub(1, 0.5 * h);
  sub(2, h);
  sub(1, 0.5 * h);
  sub(0, 0.5 * h);
  // normalized(): |q|^2 summed as Eigen reduces a 4-vector, (x^2 + z^2) + (y^2 + w^2).
  const D4 n2 = (rx * rx + rz * rz) + (ry * ry + rw * rw);
  const D4 norm = lanes::sqrt(n2);
  const D4 ox = n2 > 0 ? rx / norm : rx, oy = n2 > 0 ? ry / norm : ry, oz = n2 > 0 ? rz / norm : rz,
           ow = n2 > 0 ? rw / norm : rw;
  for (int j = 0; j < 4; ++j) *q[j] = Quat(ow[j], ox[j], oy[j], oz[j]);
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
