// Campaigns (issue 18): sweeps and ensembles of runs from one request, with their
// statistics. Registered into HttpApi's route table by add_campaign_routes():
//
//   POST   /campaigns                {name, base, vary: [{pointer, values}], seeds, then}
//                                    -> 201, Location: /campaigns/{id}
//   GET    /campaigns                newest first (limit, page_token)
//   GET    /campaigns/{id}           members, counts per state, progress
//   POST   /campaigns/{id}/cancel    cancels every member not finished
//   DELETE /campaigns/{id}           the campaign, its member runs and their files
//   GET    /campaigns/{id}/table     one row per member (format=json|csv, columns=)
//   GET    /campaigns/{id}/stats     per stage and parameter point: count, mean, sample
//                                    standard deviation, min, max of each numeric
//                                    summary field over the succeeded members
//   GET    /campaigns/{id}/history   column=, x=: the members' curves on one x grid,
//                                    with mean and standard deviation per grid point
//
// The members are the cartesian product of the `vary` lists (the last list varying
// fastest) times the seeds; with `then`, each first-stage member (a deposition) gets a
// second-stage member (an oedometer) on its result. Members are ordinary runs that
// name their campaign (runs.campaign, runs.campaign_member). A second-stage member
// waits in the queue while its sample run has not succeeded (Store::claim_next_queued)
// and is failed when the sample run fails or is canceled (SampleWatcher): chaining is
// a property of the queue, so a server restart changes nothing about it.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "sse.hpp"
#include "store.hpp"

namespace tube::server {

class HttpApi;

// Adds the routes above to `api` (called from HttpApi's constructor).
void add_campaign_routes(HttpApi& api);

// The `campaign` member of a run's JSON (GET /runs/{id}): {"id", "stage", "index",
// "point", "seed"}.
nlohmann::json campaign_of_run(const std::string& campaign_id, const std::optional<std::string>& member);

// Fails queued runs whose sample run failed or was canceled (their state published to
// the hub), once at start and whenever a run reaches a final state; a sweep every few
// seconds is the safety net for a message missed.
class SampleWatcher {
 public:
  SampleWatcher(Store& store, EventHub& hub) : store_(store), hub_(hub) {}
  SampleWatcher(const SampleWatcher&) = delete;
  SampleWatcher& operator=(const SampleWatcher&) = delete;
  ~SampleWatcher() { stop(); }
  // One sweep now; returns the runs it failed.
  std::vector<std::string> sweep();
  void start();
  void stop();

 private:
  Store& store_;
  EventHub& hub_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

// ---- the statistics, pure functions (tests/server/server_campaign_math_test.cpp) ----

// count, mean, sample standard deviation (n - 1; null when count < 2), min, max of the
// finite values, as a JSON object; count 0 gives nulls.
nlohmann::ordered_json describe(const std::vector<double>& values);

// One member's curve (x, y) resampled on `grid`: linear interpolation between the two
// rows around each grid point, null outside [first x, last x] (no extrapolation). Rows
// with a missing x or y are skipped, and so are rows whose x does not exceed the last
// kept row's (a curve is read as a function of x increasing).
std::vector<std::optional<double>> resample(const std::vector<double>& x, const std::vector<double>& y,
                                            const std::vector<double>& grid);

}  // namespace tube::server
