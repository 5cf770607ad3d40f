// Frictional contact law between rounded sub-elements (paper section 2.1,
// Fig. 3d-f; DESIGN.md section 2). Pure function: kinematics, parameters and
// tangential history in; force and new history out.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/types.hpp"
#include "law/spring.hpp"

namespace tube {

struct ContactLawParams {
  double kn;        // normal stiffness (N/m)
  double kt;        // tangential stiffness (N/m)
  double mu;        // Coulomb coefficient (-)
  double two_zeta;  // 2 x damping ratio zeta (-)
};

// Normal dashpot coefficient c_n = 2 zeta sqrt(k_n m_eff) (N s/m) for a pair of
// reduced mass m_eff (kg).
inline double normal_dashpot(const ContactLawParams& p, double meff) {
  return p.two_zeta > 0 ? p.two_zeta * std::sqrt(p.kn * meff) : 0.0;
}

// n: unit normal from body i to body j; overlap: delta_n > 0 (m); vrel: velocity
// of j's material point relative to i's at the contact point (m/s); cn: normal
// dashpot coefficient (N s/m, see normal_dashpot); dt (s). ft: tangential force on j, carried across steps (N).
// Returns the total force on j (N); the force on i is its opposite.
//
//   f_n = k_n delta_n + c_n d(delta_n)/dt, clamped at 0 (no attraction);
//   f_t <- rotate(f_t) - k_t v_t dt, capped at mu f_n (Coulomb).
//
// The dashpot acts on the normal force only and is never accumulated into the
// tangential spring, so no viscous term depends on dt.
inline Vec3 frictional_contact_force(const Vec3& n, double overlap, const Vec3& vrel,
                                     double cn, double dt, const ContactLawParams& p,
                                     Vec3& ft) {
  const double vn = vrel.dot(n);  // > 0 when separating: d(delta)/dt = -vn
  double fn = p.kn * overlap - cn * vn;
  fn = std::max(fn, 0.0);

  // Carry the spring into the current tangent plane, keeping its magnitude
  // (the contact plane rotates with the bodies).
  carry_into_plane(ft, n);
  const Vec3 vt = vrel - vn * n;
  ft -= (p.kt * dt) * vt;
  const double cap = p.mu * fn;
  const double ft2 = ft.squaredNorm();
  if (ft2 > cap * cap) ft *= cap / std::sqrt(ft2);
  return fn * n + ft;
}

}  // namespace tube
