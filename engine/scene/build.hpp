// Scene builders: a validated RunSpec becomes a World ready to step. Shared by the
// CLI, the server's child processes, the tests and bench/ (STYLE.md 17).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "spec/spec.hpp"
#include "world/world.hpp"

namespace tube {

struct BuiltScene {
  std::unique_ptr<World> world;
  double dt_critical = 0;        // stability estimate (s)
  bool dt_from_estimate = false; // the spec gave no dt: dt = kDefaultDtFraction x estimate
  std::vector<int> driven_bodies;  // indices of driven bodies (their reactions are recorded)
};

// Fraction of the stability estimate used when the spec sets no time step.
inline constexpr double kDefaultDtFraction = 0.1;

// The World's settings from a spec's contact/time/gravity groups.
WorldSettings world_settings(const RunSpec& spec);

// Builds a "scene" run. Semantic errors that need geometry are SpecErrors with
// the pointer of the offending value: an impossible shape
// (/bodies/i/shape/<kind>), bodies overlapping each other or a wall at the start
// (/bodies/i/position), a time step above the stability estimate (/time/dt).
BuiltScene build_scene(const RunSpec& spec);

// Shape of one body spec (throws std::invalid_argument on impossible geometry).
Shape make_shape(const ShapeSpec& s, const ShellGeometry& shell);

}  // namespace tube
