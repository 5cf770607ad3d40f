// Checks at submit of what a spec says about another run (issue 17, item 4): an
// oedometer on a deposition run (`oedometer.sample.run`) compresses that run's
// shells, so what the engine would refuse when it loads the sample is refused
// here, before the run is queued, with the pointer and the run's id:
//   - a `shell` group that differs from the deposition's (the engine: exit 3 at
//     /shell when the run starts);
//   - a deposition that stopped at its max_time without coming to rest (summary
//     at_rest: false), unless oedometer.sample.accept_unsettled is true (the
//     engine applies the same rule to a sample file, scene/oedometer.cpp).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "spec/spec.hpp"

namespace tube::server {

// The problems of using deposition run `sample_id` (its resolved spec and summary
// as stored; the summary may be null) as the sample of `spec`, as the REST API's
// `errors` array ([{pointer, message}], empty when there is none).
nlohmann::json sample_run_issues(const RunSpec& spec, const std::string& sample_id,
                                 const nlohmann::json& sample_spec, const nlohmann::json& sample_summary);

}  // namespace tube::server
