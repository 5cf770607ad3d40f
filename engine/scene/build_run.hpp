// The builder and driver of each run kind (spec/run_kinds.hpp names the kinds):
// the one place that turns a RunSpec into a world and its driver, for `dem run`,
// `dem validate`, the tests and bench/.
#pragma once

#include <iosfwd>
#include <memory>

#include "scene/build.hpp"
#include "scene/driver.hpp"
#include "spec/spec.hpp"

namespace tube {

struct BuiltRun {
  BuiltScene scene;
  std::unique_ptr<RunDriver> driver;
};

// The scene of spec.kind and its driver. An oedometer that starts from an inline
// deposition runs that deposition here, reporting on `log`. Throws SpecError for
// what only the built geometry shows (overlaps, a sample file that is no deposition).
BuiltRun build_run(const RunSpec& spec, std::ostream& log);

// Building is cheap for every kind but an oedometer with an inline deposition,
// which is a run of its own (`dem validate` builds only what is cheap).
bool cheap_to_build(const RunSpec& spec);

}  // namespace tube
