// Tube-shaped shells: placement of the sectors of one shell, the bonded cluster
// they form, and the yield strengths of its interfaces (DESIGN.md section 2).
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "core/types.hpp"
#include "geometry/shape.hpp"
#include "spec/spec.hpp"
#include "world/world.hpp"

namespace tube {

struct Pose {
  Vec3 position;     // centre of mass, world (m)
  Quat orientation;  // local frame of the shape -> world
};

// Poses of the `sector.sectors` sectors of one shell whose axis is the local z
// axis of `orientation`, centred at `center`. Sector k spans the angles
// [2 pi k/N - pi/N, 2 pi k/N + pi/N] about the shell's local x axis, so sector 0
// is the one make_shell_sector describes.
std::vector<Pose> shell_sector_poses(const Shape& sector, int sectors, const Vec3& center,
                                     const Quat& orientation);

// Yield forces of the interfaces, in the order they are made: f_I* is the
// spec's `bond.fI`, or, with `bond.weibull_modulus` m > 0, drawn from the
// Weibull distribution of modulus m and mean fI (scale fI / Gamma(1 + 1/m)),
// from a generator seeded with the spec's seed; f_II* is always `bond.fII`.
// The draws are the same on every platform (mt19937_64 and an explicit
// inverse CDF).
class StrengthSampler {
 public:
  StrengthSampler(const BondSettings& bond, std::uint64_t seed);
  double next_fI();
  double fII() const { return fII_; }

 private:
  double fI_, fII_, modulus_, scale_;
  std::mt19937_64 rng_;
};

// Adds one bonded shell to the world: its sectors as bodies (velocity and
// angular velocity of a rigid shell: v + omega x (x_k - center)), then one
// interface between each pair of neighbouring sectors, k and k+1 mod N, with 4
// bonds each. Records cluster `cluster` with member index k for sector k.
// Returns the bodies, sector 0 first. Throws std::logic_error if an interface
// does not get its 4 bonds (a geometry bug, not a user error).
std::vector<int> add_shell(World& w, int sector_shape, int sectors, double density,
                           const Vec3& center, const Quat& orientation, const Vec3& velocity,
                           const Vec3& angular_velocity, int cluster, StrengthSampler& strengths);

}  // namespace tube
