// What a run will cost before it is queued (issue 17, item 7): POST /runs?dry_run=1
// answers with the resolved spec, the body count and an estimated wall time.
//
// The estimate is
//   wall time = sum over the run's phases of  r_phase x bodies x T_phase
// where T_phase is the simulated time the phase will take (from the spec: a
// scene's duration; a radial plate's travel over its speed; a deposition's fall
// from its top grid layer plus settling, capped by max_time; an oedometer's
// h0 (1 - exp(-max_strain)) / plate_velocity, with h0 from the sample run's
// summary or, inline, from the shells' envelope volume at a packing fraction of
// 0.6), and r_phase the wall seconds per body and simulated second this server
// measured: the median over its last 20 succeeded runs of that phase
// (wall_time_s / (bodies x time) from their summaries; inline oedometers mix two
// phases and are not used). Without such runs a fallback measured on the
// project's 2-core machine is used, and the answer says which. It is an order
// of magnitude, not a promise: rest criteria, breakage and the machine's load
// move it by a factor of 2 or more.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spec/spec.hpp"
#include "store.hpp"

namespace tube::server {

// Bodies the run will simulate. `sample_summary`: the deposition run's summary
// for an oedometer on a run (its "sectors"), else null.
long long estimated_bodies(const RunSpec& spec, const nlohmann::json& sample_summary);

// {"bodies", "simulated_time_s", "wall_time_s", "phases": [{"phase", "simulated_time_s",
//  "seconds_per_body_per_simulated_second", "basis", "wall_time_s"}], "note"}.
// `finished`: succeeded runs of this server, newest first (their kind, summary and
// sample_run are read).
// `bodies`: the count the engine's own check built (engine_check.hpp), when known.
nlohmann::json estimate_cost(const RunSpec& spec, const nlohmann::json& sample_summary,
                             const std::vector<RunRecord>& finished, std::optional<long long> bodies = std::nullopt);

}  // namespace tube::server
