#include "campaigns.hpp"

#include <httplib.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <memory>
#include <set>

#include "campaign_json.hpp"
#include "campaign_request.hpp"
#include "campaign_results.hpp"
#include "http_api.hpp"
#include "http_request.hpp"
#include "ids.hpp"
#include "problem.hpp"
#include "spec/run_kinds.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace campaign;

namespace {

// The routes' work, on the store, executor and event hub of the HttpApi that holds them.
struct Service {
  Store& store;
  Executor& exec;
  EventHub& hub;
  const ServerConfig& cfg;
  std::function<RunRecord(const json&, const Caller&, const std::string&)> prepare;

  CampaignRecord visible(const Caller& caller, const std::string& id) {
    std::optional<CampaignRecord> c;
    if (looks_like_run_id(id)) c = store.get_campaign(id);
    if (!c || !caller.may_see(c->owner)) throw HttpError(404, "no campaign with id '" + id + "'");
    return *c;
  }

  void submit(const std::string& body, const std::string& content_type, const Caller& caller, httplib::Response& res);
  void list(const httplib::Request& req, const Caller& caller, httplib::Response& res);
  void cancel(const CampaignRecord& c, httplib::Response& res);
  void remove(const CampaignRecord& c, httplib::Response& res);
  void table(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res);
  void history(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res);
};

void Service::submit(const std::string& body, const std::string& content_type, const Caller& caller,
                     httplib::Response& res) {
  const json doc = json_body(body, content_type, "a campaign");
  const Plan plan = parse_request(doc, static_cast<std::size_t>(cfg.max_campaign_members));
  const std::size_t n = plan.members();
  if (n > static_cast<std::size_t>(cfg.max_queued_per_user))
    throw HttpError(422, "the campaign exceeds a limit of this server",
                    json::array({error(plan.vary.empty() ? "/seeds" : "/vary",
                                       std::to_string(n) + " members, but at most " +
                                           std::to_string(cfg.max_queued_per_user) +
                                           " runs may be queued or running per user on this server "
                                           "(--max-queued-per-user): the campaign could never be queued whole")}));

  CampaignRecord c;
  c.id = new_run_id();
  c.owner = caller.owner;
  c.name = plan.name;
  c.request = doc.dump();
  json params = json::array();
  for (const Vary& v : plan.vary) params.push_back(v.pointer);
  c.parameters = params.dump();
  c.seeds = json(plan.seeds).dump();
  json kinds = {{"base", plan.base_kind}};
  if (!plan.then.is_null()) kinds["then"] = plan.then_kind;
  c.kinds = kinds.dump();
  c.created_at = now_rfc3339();

  // Every member is made and validated before anything is stored (all or nothing).
  // A name that is not a string is the member's validation error, not ours.
  auto name_of = [](const json& spec) {
    return spec.contains("name") && spec["name"].is_string() ? spec["name"].get<std::string>() : std::string();
  };
  const std::string prefix = !plan.name.empty()         ? plan.name
                             : !name_of(plan.base).empty() ? name_of(plan.base)
                                                           : "campaign " + c.id.substr(0, 8);
  std::vector<RunRecord> members;
  json errors = json::array();
  std::set<std::string> seen;  // (pointer, message) reported once
  std::size_t problems = 0;
  const std::size_t nseeds = std::max<std::size_t>(1, plan.seeds.size());
  for (std::size_t pt = 0; pt < plan.points; ++pt) {
    std::vector<std::size_t> idx(plan.vary.size());
    for (std::size_t k = plan.vary.size(), rest = pt; k-- > 0;) {
      idx[k] = rest % plan.vary[k].values.size();
      rest /= plan.vary[k].values.size();
    }
    json point = json::object();
    for (std::size_t k = 0; k < plan.vary.size(); ++k) point[plan.vary[k].pointer] = plan.vary[k].values[idx[k]];
    for (std::size_t si = 0; si < nseeds; ++si) {
      const std::optional<std::int64_t> seed =
          plan.seeds.empty() ? std::nullopt : std::optional<std::int64_t>(plan.seeds[si]);
      const std::string label = point_label(plan, idx, seed);
      const std::size_t index = pt * nseeds + si;
      auto make = [&](const std::string& stage, json spec, const std::string& pending) -> std::optional<RunRecord> {
        try {
          RunRecord r = prepare(spec, caller, pending);
          r.campaign = c.id;
          json seed_value = seed ? json(*seed) : parse_or(r.spec, json::object()).value("seed", json(nullptr));
          r.campaign_member = json({{"stage", stage}, {"index", index}, {"point", point}, {"seed", seed_value}}).dump();
          return r;
        } catch (const HttpError& e) {
          if (e.status() != 422 || !e.errors().is_array()) throw;
          for (const json& err : e.errors()) {
            const std::string sp = err.value("pointer", std::string());
            const std::string msg = err.value("message", std::string());
            const std::string rp = request_pointer(plan, stage, sp, idx, si);
            ++problems;
            if (!seen.insert(rp + "\n" + msg).second || errors.size() >= kMaxErrors) continue;
            errors.push_back({{"pointer", rp},
                              {"spec_pointer", sp},
                              {"stage", stage},
                              {"member", index},
                              {"point", point},
                              {"seed", seed ? json(*seed) : json(nullptr)},
                              {"message", stage + " member " + std::to_string(index) +
                                              (label.empty() ? "" : " (" + label + ")") + ", " +
                                              (sp.empty() ? "the spec" : sp) + ": " + msg}});
          }
          return std::nullopt;
        }
      };
      json spec = plan.base;
      try {
        for (std::size_t k = 0; k < plan.vary.size(); ++k)
          spec[json::json_pointer(plan.vary[k].pointer)] = plan.vary[k].values[idx[k]];
      } catch (const json::exception& e) {
        throw invalid(json::array({error("/vary", std::string("a value cannot be set in base: ") + e.what())}));
      }
      if (seed) spec["seed"] = *seed;
      spec["name"] = prefix + (label.empty() ? "" : " [" + label + "]");
      auto parent = make("base", spec, "");
      if (parent) members.push_back(*parent);
      if (plan.then.is_null()) continue;
      json child = plan.then;
      // A placeholder id when the parent is invalid: the child's own errors still show.
      const std::string parent_id = parent ? parent->id : new_run_id();
      json sample = {{"run", parent_id}};
      if (plan.then.contains("oedometer") && plan.then["oedometer"].is_object() &&
          plan.then["oedometer"].contains("sample") && plan.then["oedometer"]["sample"].is_object() &&
          plan.then["oedometer"]["sample"].contains("accept_unsettled"))
        sample["accept_unsettled"] = plan.then["oedometer"]["sample"]["accept_unsettled"];
      child["oedometer"]["sample"] = sample;
      if (seed) child["seed"] = *seed;
      const std::string then_prefix = name_of(plan.then).empty() ? prefix : name_of(plan.then);
      child["name"] = then_prefix + (label.empty() ? "" : " [" + label + "]");
      if (auto r = make("then", child, parent_id); r && parent) members.push_back(*r);
    }
  }
  if (!errors.empty())
    throw HttpError(422, "the campaign is not valid: " + std::to_string(problems) + " problem(s) in its members" +
                             (errors.size() < problems ? " (each distinct one listed once)" : ""),
                    errors);

  const std::int64_t queued = store.count_unfinished(caller.owner);
  bool stored = false;
  try {
    stored = store.insert_campaign(c, members, cfg.max_queued_per_user);
  } catch (const SampleGone& e) {
    // A base oedometer's sample run deleted since it was checked.
    throw HttpError(422, "the campaign is not valid",
                    json::array({{{"pointer", "/base/oedometer/sample/run"}, {"message", e.what()}}}));
  }
  if (!stored)
    throw HttpError(429, "'" + caller.owner + "' has " + std::to_string(queued) +
                             " runs queued or running; the campaign's " + std::to_string(members.size()) +
                             " members would pass the limit of " + std::to_string(cfg.max_queued_per_user) +
                             " (--max-queued-per-user): wait for some to finish")
        .header("Retry-After", "60");
  for (const RunRecord& r : members) hub.publish(r.id, "state", json({{"id", r.id}, {"state", r.state}}).dump());
  exec.notify();
  res.set_header("Location", "/campaigns/" + c.id);
  send_json(res, 201, campaign_json(c, members, true));
}

void Service::list(const httplib::Request& req, const Caller& caller, httplib::Response& res) {
  const int limit = int_param(req, "limit", 50, 1, 1000);
  const std::optional<std::int64_t> before = page_token_param(req);
  auto rows = store.list_campaigns(caller.admin ? std::nullopt : std::optional<std::string>(caller.owner), limit, before);
  const bool more = static_cast<int>(rows.size()) > limit;
  if (more) rows.resize(static_cast<std::size_t>(limit));
  json out = {{"campaigns", json::array()}, {"next_page_token", nullptr}};
  for (const auto& c : rows) out["campaigns"].push_back(campaign_json(c, store.campaign_runs(c.id), false));
  if (more) out["next_page_token"] = std::to_string(rows.back().seq);
  send_json(res, 200, out);
}

void Service::cancel(const CampaignRecord& c, httplib::Response& res) {
  auto members = store.campaign_runs(c.id);
  // Second-stage members first: canceling a first-stage member first would let its
  // waiting child be failed ("sample run ... was canceled") before its own cancel.
  std::stable_sort(members.begin(), members.end(),
                   [](const RunRecord& a, const RunRecord& b) { return stage_of(a) == "then" && stage_of(b) != "then"; });
  bool any = false, signalled = false;
  for (const RunRecord& r : members) {
    if (is_final_state(r.state)) continue;
    if (!any) store.mark_campaign_canceled(c.id, now_rfc3339());
    any = true;
    const CancelResult cr = exec.cancel(r.id);
    signalled = signalled || cr == CancelResult::canceling;
  }
  if (!any) throw HttpError(409, "campaign " + c.id + " has finished already: every member has ended");
  json j = campaign_json(*store.get_campaign(c.id), store.campaign_runs(c.id), true);
  j["cancel_requested"] = true;
  send_json(res, signalled ? 202 : 200, j);
}

void Service::remove(const CampaignRecord& c, httplib::Response& res) {
  const auto members = store.campaign_runs(c.id);
  std::set<std::string> mine;
  for (const RunRecord& r : members) mine.insert(r.id);
  for (const RunRecord& r : members) {
    if (!is_final_state(r.state))
      throw HttpError(409, "campaign " + c.id + " has members queued or running (" + r.id + " is " + r.state +
                               "): cancel it first, only a finished campaign can be deleted");
  }
  for (const RunRecord& r : members)
    if (makes_sample(r.kind) && store.sample_in_use(r.id))
      throw HttpError(409, "member " + r.id + " is the sample of a queued or running run outside the campaign");
  // The rows first: a crash between the two leaves orphan folders, never a run whose
  // files are gone.
  if (!store.delete_campaign(c.id)) throw HttpError(409, "campaign " + c.id + " changed while it was being deleted: try again");
  for (const RunRecord& r : members) {
    std::error_code ec;
    fs::remove_all(exec.run_dir(r.id), ec);
  }
  res.status = 204;
}

void Service::table(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res) {
  const std::string format = req.has_param("format") ? req.get_param_value("format") : "json";
  if (format != "json" && format != "csv") throw HttpError(400, "format must be json or csv (got '" + format + "')");
  const Table t = member_table(c, store.campaign_runs(c.id));
  std::vector<std::size_t> pick;
  if (const auto names = list_param(req, "columns"); !names.empty()) {
    std::vector<std::string> unknown;
    for (const std::string& name : names) {
      const auto it = std::find(t.columns.begin(), t.columns.end(), name);
      if (it == t.columns.end()) unknown.push_back(name);
      else pick.push_back(static_cast<std::size_t>(it - t.columns.begin()));
    }
    if (!unknown.empty())
      throw HttpError(400, "unknown column(s) " + json(unknown).dump() + "; this campaign's table has " + json(t.columns).dump());
  } else {
    for (std::size_t k = 0; k < t.columns.size(); ++k) pick.push_back(k);
  }
  if (format == "json") {
    send_json(res, 200, table_json(t, pick));
    return;
  }
  res.set_header("Content-Disposition", "inline; filename=\"" + c.id + "-table.csv\"");
  res.set_content(table_csv(t, pick), "text/csv; charset=utf-8");
}

void Service::history(const CampaignRecord& c, const httplib::Request& req, httplib::Response& res) {
  if (!req.has_param("column") || req.get_param_value("column").empty())
    throw HttpError(400, "column is required: the history column to average, e.g. column=axial_stress");
  const std::string column = req.get_param_value("column");
  const std::string xname = req.has_param("x") && !req.get_param_value("x").empty() ? req.get_param_value("x") : "time";
  const json kinds = parse_or(c.kinds, json::object());
  const std::string stage = req.has_param("stage") ? req.get_param_value("stage") : kinds.contains("then") ? "then" : "base";
  if (!kinds.contains(stage))
    throw HttpError(400, "stage must be " + std::string(kinds.contains("then") ? "base or then" : "base") +
                             " for this campaign (got '" + stage + "')");
  const int npoints = int_param(req, "points", 101, 2, 2001);
  const HistoryQuery q{stage, kinds[stage].get<std::string>(), xname, column, npoints};
  send_json(res, 200, history_json(c, store.campaign_runs(c.id), q, store));
}

}  // namespace

void add_campaign_routes(HttpApi& api) {
  using Ctx = HttpApi::Ctx;
  auto svc = std::make_shared<Service>(Service{
      api.store_, api.exec_, api.hub_, api.cfg_,
      [&api](const json& doc, const Caller& caller, const std::string& pending) {
        return api.prepare_run(doc, caller, pending);
      }});
  const std::string id = "/campaigns/([^/]+)";
  api.route("POST", "/campaigns", [&api, svc](Ctx& c) {
    const std::string body = api.read_body(c);
    api.check_disk_quota(c.caller.owner);
    svc->submit(body, c.req.get_header_value("Content-Type"), c.caller, c.res);
  });
  api.route("GET", "/campaigns", [svc](Ctx& c) { svc->list(c.req, c.caller, c.res); });
  api.route("GET", id, [svc](Ctx& c) {
    const CampaignRecord k = svc->visible(c.caller, c.match[1]);
    send_json(c.res, 200, campaign_json(k, svc->store.campaign_runs(k.id), true));
  });
  api.route("DELETE", id, [svc](Ctx& c) { svc->remove(svc->visible(c.caller, c.match[1]), c.res); });
  api.route("POST", id + "/cancel", [svc](Ctx& c) { svc->cancel(svc->visible(c.caller, c.match[1]), c.res); });
  api.route("GET", id + "/table", [svc](Ctx& c) { svc->table(svc->visible(c.caller, c.match[1]), c.req, c.res); });
  api.route("GET", id + "/stats", [svc](Ctx& c) {
    const CampaignRecord k = svc->visible(c.caller, c.match[1]);
    send_json(c.res, 200, stats_json(k, svc->store.campaign_runs(k.id)));
  });
  api.route("GET", id + "/history", [svc](Ctx& c) { svc->history(svc->visible(c.caller, c.match[1]), c.req, c.res); });
}

}  // namespace tube::server
