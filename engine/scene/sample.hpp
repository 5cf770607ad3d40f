// The paper's sample runs (sections 3.1-3.3): gravity deposition of shells into
// a cylindrical mould, and oedometric compression of the deposited sample.
#pragma once

#include <memory>

#include "scene/build.hpp"
#include "scene/driver.hpp"

namespace tube {

struct SampleScene {
  BuiltScene scene;
  std::unique_ptr<RunDriver> driver;
};

// Mould: a plane "bottom" at z = 0 (normal +z) and a cylinder "mould" of the
// deposition's diameter about the z axis. Shells are placed on a square grid of
// layers (spacing: twice the shell's bounding radius plus grid_gap), each with a
// uniformly random orientation and a velocity of initial_speed in a uniformly
// random direction (one seeded generator, spec.seed). Bonds are unbreakable and
// the friction between shells is deposition.friction. The run ends when the
// kinetic energy has stayed below rest_kinetic_energy x N m_shell g R_ext for
// rest_time (or at max_time, at_rest = false in the summary).
SampleScene build_deposition(const RunSpec& spec);

// The sample of a finished deposition (oedometer.sample.file, or an inline
// deposition run first in the same world), an upper plate "top" put on the
// packing and driven down at plate_velocity to max_strain, friction switched to
// oedometer.friction, bonds breakable.
SampleScene build_oedometer(const RunSpec& spec, std::ostream& log);

}  // namespace tube
