// Scene builders: a validated RunSpec becomes a World ready to step. Shared by the
// CLI, the server's child processes, the tests and bench/ (STYLE.md 17).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "spec/spec.hpp"
#include "spec/spec_error.hpp"
#include "world/world.hpp"

namespace tube {

struct BuiltScene {
  std::unique_ptr<World> world;
  double dt_critical = 0;        // stability estimate (s)
  TimeStepEstimate estimate;     // and its parts (fastest bonded mode, contact bound)
  bool dt_from_estimate = false; // the spec gave no dt: dt = time.dt_fraction x estimate
  std::vector<int> driven_bodies;  // indices of driven bodies (their reactions are recorded)
};

// Stability check and default time step of a built world (shared by every run
// kind): sets out.dt_critical, out.estimate and the world's dt; a spec dt above
// the estimate is an issue at /time/dt. Without a spec dt: dt = time.dt_fraction
// (default 0.4: omega dt <= 0.8 for every mode, against 2 for instability) x the
// estimate, and with time.adaptive the World re-chooses it at every rebuild.
void choose_time_step(const RunSpec& spec, BuiltScene& out, std::vector<SpecIssue>& issues);

// Overlaps at the start, one issue per body pair at /bodies/i/position (at most
// 20 listed).
void check_initial_overlaps(const RunSpec& spec, World& w, std::vector<SpecIssue>& issues);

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
