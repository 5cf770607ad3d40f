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
//
// The parts: campaign_request (the request read and checked), campaign_json (the
// campaign's JSON, a member's campaign read back), campaign_results (table, stats,
// history), campaign_math (the statistics), sample_watcher; this file's .cpp holds the
// routes.
#pragma once

namespace tube::server {

class HttpApi;

// Adds the routes above to `api` (called from HttpApi's constructor).
void add_campaign_routes(HttpApi& api);

}  // namespace tube::server
