// Placement of the sectors of a tube-shaped shell (DESIGN.md section 2).
#pragma once

#include <vector>

#include "core/types.hpp"
#include "geometry/shape.hpp"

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

}  // namespace tube
