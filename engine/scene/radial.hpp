// The radial compression run (paper section 2.2, Fig. 4): one shell between two
// rigid plates, its axis horizontal, the lower plate fixed and the upper plate
// driven down at radial.plate_velocity.
#pragma once

#include <memory>

#include "scene/build.hpp"
#include "scene/driver.hpp"

namespace tube {

struct RadialScene {
  BuiltScene scene;
  std::unique_ptr<RunDriver> driver;
};

// Geometry: the shell's axis is the world y axis, its centre at the origin; the
// plates are horizontal planes touching its skin exactly (no gap, no overlap),
// "lower" (normal +z) and "upper" (normal -z). The shell is turned about its
// axis so that a cut plane between two sectors points straight up
// (cut_under_plates, radial.orientation_angle = 0), then by
// radial.orientation_angle more.
RadialScene build_radial(const RunSpec& spec);

}  // namespace tube
