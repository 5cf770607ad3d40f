// The runs of the REST API (DESIGN.md section 6): submit (the spec checked and admitted:
// prepare_run), list, get, cancel, delete.
#include "http_api.hpp"

// Before httplib.h: it brings <resolv.h>, whose `_res` macro breaks Eigen (spec/).
#include "spec/parse.hpp"
#include "spec/spec_error.hpp"

#include <httplib.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "campaign_json.hpp"
#include "engine_check.hpp"
#include "estimate.hpp"
#include "http_request.hpp"
#include "ids.hpp"
#include "problem.hpp"
#include "retention.hpp"
#include "submit_checks.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

json parse_or_null(const std::optional<std::string>& text) {
  if (!text) return nullptr;
  try {
    return json::parse(*text);
  } catch (...) {
    return *text;
  }
}

// A JSON pointer (RFC 6901) into `doc`, or nullptr.
const json* at_pointer(const json& doc, const std::string& ptr) {
  try {
    const json::json_pointer p(ptr);
    return doc.contains(p) ? &doc.at(p) : nullptr;
  } catch (...) {
    return nullptr;
  }
}

// POST /runs?dry_run=1: check and estimate, queue nothing. Any other query
// parameter, or another value, is a 400 (a typo must not queue a run).
bool dry_run_param(const httplib::Request& req) {
  check_params(req, {"dry_run"});
  if (!req.has_param("dry_run")) return false;
  const std::string value = req.get_param_value("dry_run");
  if (value == "1" || value == "true") return true;
  if (value != "0" && value != "false")
    throw HttpError(400, "dry_run must be 1, true, 0 or false (got '" + value + "')");
  return false;
}

}  // namespace

RunRecord HttpApi::visible_run(Ctx& c, const std::string& id) {
  std::optional<RunRecord> r;
  if (looks_like_run_id(id)) r = store_.get_run(id);
  // Someone else's run is as absent as a run that never was: ids do not leak.
  if (!r || !c.caller.may_see(r->owner)) throw HttpError(404, "no run with id '" + id + "'");
  return *r;
}

json HttpApi::run_json(const RunRecord& r, bool with_spec) {
  const std::string self = "/runs/" + r.id;
  json j = {{"id", r.id},
            {"name", r.name},
            {"kind", r.kind},
            {"owner", r.owner},
            {"state", r.state},
            {"progress", r.progress},
            {"progress_detail", parse_or_null(r.progress_detail)},
            {"created_at", r.created_at},
            {"started_at", r.started_at ? json(*r.started_at) : json(nullptr)},
            {"finished_at", r.finished_at ? json(*r.finished_at) : json(nullptr)},
            {"threads", r.threads},
            {"attempts", r.attempts},
            {"summary", parse_or_null(r.summary)},
            {"error", r.error ? json(*r.error) : json(nullptr)},
            {"exit_status", r.exit_status ? json(*r.exit_status) : json(nullptr)},
            {"history_columns", json::parse(r.history_columns)},
            {"links",
             {{"self", self},
              {"history", self + "/history"},
              {"events", self + "/events"},
              {"result", self + "/result.h5"},
              {"xdmf", self + "/result.xdmf"},
              {"log", self + "/log"}}}};
  if (r.sample_run) j["sample_run"] = *r.sample_run;
  // Launchers: what started its last attempt (null: nothing yet), its Slurm job,
  // and why a queued run waits (Slurm's reason: Priority, Resources, ...).
  j["launcher"] = r.launcher ? json(*r.launcher) : json(nullptr);
  j["slurm_job_id"] = r.slurm_job_id ? json(*r.slurm_job_id) : json(nullptr);
  j["queue_reason"] = r.state == "queued" && r.queue_reason ? json(*r.queue_reason) : json(nullptr);
  if (r.campaign) j["campaign"] = campaign_of_run(*r.campaign, r.campaign_member);
  if (with_spec) j["spec"] = json::parse(r.spec);
  return j;
}

void HttpApi::submit(Ctx& c) {
  const bool dry_run = dry_run_param(c.req);  // before the body: a bad query is 400 whatever the body
  const std::string body = read_body(c);
  const json doc = json_body(body, c.req.get_header_value("Content-Type"), "a run spec");
  if (dry_run) {
    json answer;
    prepare_run(doc, c.caller, "", &answer);
    send_json(c.res, 200, answer);
    return;
  }
  RunRecord rec = prepare_run(doc, c.caller);
  if (store_.count_unfinished(rec.owner) >= cfg_.max_queued_per_user)
    throw HttpError(429, "'" + rec.owner + "' has " + std::to_string(cfg_.max_queued_per_user) +
                             " runs queued or running already (--max-queued-per-user): wait for one to finish")
        .header("Retry-After", "60");
  check_disk_quota(rec.owner);
  try {
    store_.insert_run(rec);
  } catch (const SampleGone& e) {
    throw HttpError(422, "the spec is not valid",
                    json::array({{{"pointer", "/oedometer/sample/run"}, {"message", e.what()}}}));
  }
  hub_.publish(rec.id, "state", json({{"id", rec.id}, {"state", rec.state}}).dump());  // for GET /events
  exec_.notify();
  c.res.set_header("Location", "/runs/" + rec.id);
  send_json(c.res, 201, run_json(rec));
}

RunRecord HttpApi::prepare_run(const json& doc, const Caller& caller, const std::string& pending_sample,
                               json* dry_run) {
  // A path on the server's disk is not the user's to name: samples come from runs.
  if (at_pointer(doc, "/oedometer/sample/file"))
    throw HttpError(422, "the spec is not valid",
                    json::array({{{"pointer", "/oedometer/sample/file"},
                                  {"message", "file paths are not accepted by the server: give {\"run\": "
                                              "\"<id of a succeeded deposition run>\" instead"}}}));
  RunSpec spec;
  try {
    spec = parse_spec(doc);
  } catch (const SpecError& e) {
    if (e.syntax()) throw HttpError(400, std::string("the body is not JSON: ") + e.what());
    throw HttpError(422, "the spec is not valid: " + std::to_string(e.issues().size()) + " problem(s)",
                    issues_to_json(e.issues()));
  }
  auto limit_error = [](const std::string& ptr, const std::string& msg) {
    return HttpError(422, "the spec exceeds a limit of this server", json::array({{{"pointer", ptr}, {"message", msg}}}));
  };
  // Limits of this server (422: the spec is valid but too big to run here).
  const json& res = spec.resolved;
  for (const char* ptr : {"/deposition/clusters", "/oedometer/sample/deposition/clusters"}) {
    const json* n = at_pointer(res, ptr);
    if (n && n->is_number() && n->get<double>() > cfg_.max_shells)
      throw limit_error(ptr, "at most " + std::to_string(cfg_.max_shells) + " shells on this server (--max-shells); got " +
                                 n->dump());
  }
  if (spec.kind == RunKind::scene) {
    if (static_cast<int>(spec.scene.shells.size()) > cfg_.max_shells)
      throw limit_error("/shells", "at most " + std::to_string(cfg_.max_shells) + " shells on this server (--max-shells)");
    if (static_cast<int>(spec.scene.bodies.size()) > cfg_.max_bodies)
      throw limit_error("/bodies", "at most " + std::to_string(cfg_.max_bodies) + " bodies on this server (--max-bodies)");
  }

  RunRecord rec;
  rec.id = new_run_id();
  rec.owner = caller.owner;
  rec.kind = kind_name(spec.kind);
  rec.name = spec.name;
  rec.spec = res.dump();
  json engine_spec = res;
  json check_spec = res;  // what the engine's check at submit reads (a sample by its file)
  json sample_summary;  // the sample run's, for the checks and the estimate
  std::string sample_file, sample_name;  // its result.h5, and what to call it in messages
  if (spec.kind == RunKind::oedometer && spec.oedometer.source == OedometerSpec::Source::run) {
    const std::string sid = spec.oedometer.sample_run;
    const std::string ptr = "/oedometer/sample/run";
    // A pending sample is a deposition stored together with this run: it has not run
    // yet, and this one waits in the queue until it has succeeded.
    if (pending_sample.empty() || sid != pending_sample) {
      std::optional<RunRecord> s;
      if (looks_like_run_id(sid)) s = store_.get_run(sid);
      if (!s || !caller.may_see(s->owner))
        throw HttpError(422, "the spec is not valid", json::array({{{"pointer", ptr}, {"message", "no run with id '" + sid + "'"}}}));
      if (!makes_sample(s->kind))
        throw HttpError(422, "the spec is not valid",
                        json::array({{{"pointer", ptr}, {"message", "run " + sid + " is a " + s->kind + " run, not a deposition"}}}));
      const fs::path file = fs::absolute(fs::path(exec_.run_dir(sid)) / "result.h5");
      if (s->state != "succeeded" || !fs::exists(file))
        throw HttpError(422, "the spec is not valid",
                        json::array({{{"pointer", ptr},
                                      {"message", "deposition run " + sid + " has not succeeded (state: " + s->state + ")"}}}));
      sample_summary = parse_or_null(s->summary);
      if (json issues = sample_run_issues(spec, sid, json::parse(s->spec), sample_summary); !issues.empty())
        throw HttpError(422, "the spec is not valid: " + std::to_string(issues.size()) + " problem(s)", issues);
      // The engine's check at submit reads the file; its messages name the run.
      check_spec["oedometer"]["sample"] = {{"file", file.string()}};
      if (spec.oedometer.accept_unsettled) check_spec["oedometer"]["sample"]["accept_unsettled"] = true;
      sample_file = file.string();
      sample_name = "deposition run " + sid;
    }
    // The engine reads it by id too (dem run --runs-dir): its result.h5 keeps the
    // spec as the user wrote it, with no server path in it.
    rec.sample_run = sid;
  }
  // The engine's own checks: what only building the scene finds (engine_check.hpp).
  const EngineCheck check = engine_validate(engine_.path, (fs::path(cfg_.data_dir) / "tmp").string(), check_spec.dump(),
                                            30, sample_file, sample_name);
  if (check.ran && !check.valid)
    throw HttpError(422, "the spec is not valid: " + std::to_string(check.errors.size()) + " problem(s)", check.errors);
  if (!check.ran) std::cerr << "dem-server: a submitted " << kind_name(spec.kind) << " spec was not checked by the engine: " << check.note << "\n";
  if (dry_run) {
    ListQuery done;
    done.state = "succeeded";
    done.limit = 200;
    *dry_run = {{"dry_run", true},
                {"kind", kind_name(spec.kind)},
                {"spec", res},
                {"estimate", estimate_cost(spec, sample_summary, store_.list_runs(done), check.bodies)}};
    (*dry_run)["bodies"] = (*dry_run)["estimate"]["bodies"];
  }
  rec.engine_spec = engine_spec.dump();
  const int per_run = std::max(1, cfg_.max_threads / std::max(1, cfg_.workers));
  rec.threads = spec.threads > 0 ? std::min(spec.threads, cfg_.max_threads) : per_run;
  rec.created_at = now_rfc3339();
  return rec;
}

void HttpApi::check_disk_quota(const std::string& owner) {
  if (cfg_.max_disk_per_user == 0) return;
  // 507, not 429: waiting does not help, only deleting runs does (the quota is the
  // user's share of the server's storage).
  const std::uint64_t used = owner_disk_bytes(store_, exec_.runs_root(), owner);
  if (used >= cfg_.max_disk_per_user)
    throw HttpError(507, "the runs of '" + owner + "' hold " + human_bytes(used) + " of files, at or over " +
                             "this server's quota of " + human_bytes(cfg_.max_disk_per_user) +
                             " per user (--max-disk-per-user): delete finished runs (DELETE /runs/{id}) "
                             "to submit new ones");
}

void HttpApi::list(Ctx& c) {
  check_params(c.req, {"state", "kind", "limit", "page_token"});
  ListQuery q;
  if (!c.caller.admin) q.owner = c.caller.owner;
  if (c.req.has_param("state")) {
    const std::string s = c.req.get_param_value("state");
    if (!is_state(s))
      throw HttpError(400, "unknown state '" + s + "' (queued, running, succeeded, failed, canceled)");
    q.state = s;
  }
  if (c.req.has_param("kind")) {
    const std::string k = c.req.get_param_value("kind");
    const auto kinds = run_kinds();
    if (std::find(kinds.begin(), kinds.end(), k) == kinds.end())
      throw HttpError(400, "unknown kind '" + k + "'; the kinds are " + json(kinds).dump());
    q.kind = k;
  }
  q.limit = int_param(c.req, "limit", q.limit, 1, 1000);
  q.before_seq = page_token_param(c.req);
  auto rows = store_.list_runs(q);
  json out = {{"runs", json::array()}, {"next_page_token", nullptr}};
  const bool more = static_cast<int>(rows.size()) > q.limit;
  if (more) rows.resize(static_cast<std::size_t>(q.limit));
  for (const auto& r : rows) out["runs"].push_back(run_json(r, false));
  if (more) out["next_page_token"] = std::to_string(rows.back().seq);
  send_json(c.res, 200, out);
}

void HttpApi::get_run(Ctx& c) { send_json(c.res, 200, run_json(visible_run(c, c.match[1]))); }

void HttpApi::delete_run(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  if (!is_final_state(r.state))
    throw HttpError(409, "run " + r.id + " is " + r.state + ": cancel it first, only finished runs can be deleted");
  // A deposition stays while oedometers name it as their sample: their specs say
  // `sample.run` = this id, and what they measured is only checkable (or rerun)
  // with it. Deleting the oedometers first frees it.
  auto refuse_dependants = [&] {
    std::vector<std::string> mine;
    std::size_t others = 0;
    for (const auto& [dep, owner] : store_.dependants(r.id)) {
      if (c.caller.may_see(owner)) mine.push_back(dep);
      else ++others;
    }
    if (mine.empty() && others == 0) return;
    std::string names;
    for (std::size_t k = 0; k < mine.size(); ++k) names += (k ? ", " : "") + mine[k];
    const std::size_t n = mine.size() + others;
    throw HttpError(409, "run " + r.id + " is the sample of " + std::to_string(n) + " oedometer run" +
                             (n == 1 ? "" : "s") + (names.empty() ? "" : ": " + names) +
                             (others ? (names.empty() ? " " : " and ") + std::to_string(others) + " of other users"
                                     : std::string()) +
                             "; delete " + (n == 1 ? "it" : "them") + " first");
  };
  if (makes_sample(r.kind)) refuse_dependants();
  // The row first: a crash between the two leaves an orphan folder, never a run
  // whose files are gone. The store refuses again if an oedometer on it came in
  // since the check above.
  if (!store_.delete_run(r.id)) {
    refuse_dependants();
    throw HttpError(404, "no run with id '" + r.id + "'");
  }
  std::error_code ec;
  fs::remove_all(exec_.run_dir(r.id), ec);
  c.res.status = 204;
}

void HttpApi::cancel(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  switch (exec_.cancel(r.id)) {
    case CancelResult::not_found: throw HttpError(404, "no run with id '" + r.id + "'");
    case CancelResult::already_finished: {
      const auto now = store_.get_run(r.id);
      throw HttpError(409, "run " + r.id + " has finished already (" + (now ? now->state : r.state) + ")");
    }
    case CancelResult::canceled: send_json(c.res, 200, run_json(*store_.get_run(r.id))); return;
    case CancelResult::canceling: {
      // The child has been sent SIGTERM; the state becomes canceled when it is gone.
      json j = run_json(*store_.get_run(r.id));
      j["cancel_requested"] = true;
      send_json(c.res, 202, j);
      return;
    }
  }
}

}  // namespace tube::server
