// The deposition run's pieces the oedometer shares (sample.hpp has the builders).
// Internal to scene/.
#pragma once

#include <iosfwd>

#include <nlohmann/json.hpp>

#include "scene/build.hpp"

namespace tube {

// An oedometer's inline deposition (oedometer.sample.deposition): builds
// scene.world as build_deposition does, runs the deposition to its end in it
// (logging to `log`), and leaves the upper plate on the sample: where the seating
// plate measured h0, else on the highest skin point. Returns the deposition's
// summary. Throws SpecError as build_deposition does; a World that reports a
// problem stops it early (the run loop then reports it).
nlohmann::json deposit_inline(const RunSpec& spec, const DepositionSpec& d, BuiltScene& scene,
                              std::ostream& log);

}  // namespace tube
