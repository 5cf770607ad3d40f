// Four doubles as one value (GCC/Clang vector extension): arithmetic on it is
// lane-wise IEEE, so a kernel written once per lane gives, lane by lane, the
// bits of the same operations on scalars (the build has -ffp-contract=off: no
// fused multiply-add on either side). Four lanes fill one 256-bit register.
// Used where the hot loops handle four independent items at once: the drift
// stage's free rotations (world/rotation.hpp) and an interface's four bonds
// (law/bond_law.hpp).
#pragma once

#include <cmath>

#ifdef __AVX__
#include <immintrin.h>
#endif

namespace tube::lanes {

using D4 = double __attribute__((vector_size(32)));

inline D4 splat(double x) { return D4{x, x, x, x}; }

inline D4 abs(D4 x) {
  D4 r;
  for (int j = 0; j < 4; ++j) r[j] = std::abs(x[j]);
  return r;
}

// Correctly rounded, as std::sqrt.
inline D4 sqrt(D4 x) {
#ifdef __AVX__
  return reinterpret_cast<D4>(_mm256_sqrt_pd(reinterpret_cast<__m256d>(x)));
#else
  D4 r;
  for (int j = 0; j < 4; ++j) r[j] = std::sqrt(x[j]);
  return r;
#endif
}

// Lane-wise select: c ? a : b, c a lane comparison's result (all bits set or none).
template <class M>
inline D4 select(M c, D4 a, D4 b) {
  return c ? a : b;
}

}  // namespace tube::lanes
