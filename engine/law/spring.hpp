// The tangential spring of a contact or a bond carried into the current contact
// plane (paper section 2.1; DESIGN.md section 2): the plane turns with the
// bodies, so the spring's component along the new normal n (unit) is removed and
// its magnitude kept. Shared by the contact law and the bond law.
#pragma once

#include <cmath>

#include "core/types.hpp"

namespace tube {

inline void carry_into_plane(Vec3& f, const Vec3& n) {
  const double f2_old = f.squaredNorm();
  if (f2_old > 0) {
    f -= f.dot(n) * n;
    const double f2_new = f.squaredNorm();
    if (f2_new > 0) f *= std::sqrt(f2_old / f2_new);
  }
}

}  // namespace tube
