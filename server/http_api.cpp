#include "http_api.hpp"

// Before httplib.h: it brings <resolv.h>, whose `_res` macro breaks Eigen (spec/).
#include "spec/parse.hpp"
#include "spec/spec_error.hpp"

#include <httplib.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include "embedded.hpp"
#include "guarded_server.hpp"
#include "ids.hpp"
#include "problem.hpp"
#include "retention.hpp"
#include "web.hpp"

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

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, ',')) {
    cur.erase(0, cur.find_first_not_of(" \t"));
    cur.erase(cur.find_last_not_of(" \t") + 1);
    out.push_back(cur);
  }
  if (!s.empty() && s.back() == ',') out.push_back("");
  return out;
}

bool is_json_media_type(const std::string& ct) {
  std::string t = ct.substr(0, ct.find(';'));
  t.erase(t.find_last_not_of(" \t") + 1);
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  return t == "application/json" || (t.rfind("application/", 0) == 0 && t.size() > 5 &&
                                      t.compare(t.size() - 5, 5, "+json") == 0);
}

// Query parameters a route does not take are an error, not silently ignored: a
// typo such as `?stat=running` would otherwise list every run. A parameter given
// twice is one too (only one value would count).
void check_params(const httplib::Request& req, const std::vector<std::string>& known) {
  std::set<std::string> seen;
  for (const auto& [name, value] : req.params) {
    if (std::find(known.begin(), known.end(), name) == known.end())
      throw HttpError(400, "unknown query parameter '" + name + "'; " + req.path + " takes " +
                               (known.empty() ? std::string("none") : json(known).dump()));
    if (!seen.insert(name).second) throw HttpError(400, "the query parameter '" + name + "' is given twice");
  }
}

void send_json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

}  // namespace

std::vector<std::string> split_row(const std::string& data) {
  std::vector<std::string> out;
  if (data.size() < 2) return out;
  std::size_t start = 1;
  const std::size_t end = data.size() - 1;  // the ']'
  while (start <= end) {
    std::size_t comma = data.find(',', start);
    if (comma == std::string::npos || comma > end) comma = end;
    out.push_back(data.substr(start, comma - start));
    start = comma + 1;
    if (comma == end) break;
  }
  return out;
}

std::vector<std::string> contract_columns(const std::string& kind) {
  std::vector<std::string> c = {"step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                                "clusters_broken_fraction", "fragments"};
  std::vector<std::string> extra;
  if (kind == "radial") extra = {"plate_displacement", "plate_force"};
  if (kind == "deposition") extra = {"packing_height", "number_density", "void_ratio", "void_ratio_star"};
  if (kind == "oedometer")
    extra = {"axial_strain", "axial_stress", "bottom_stress", "sample_height", "void_ratio", "void_ratio_star",
             "inertial_number"};
  c.insert(c.end(), extra.begin(), extra.end());
  return c;
}

HttpApi::HttpApi(Store& store, Executor& exec, EventHub& hub, Metrics& counters, const ServerConfig& cfg,
                 EngineInfo engine)
    : store_(store), exec_(exec), hub_(hub), metrics_(counters), cfg_(cfg), engine_(std::move(engine)),
      auth_(store), throttle_(cfg.auth_failures) {
  add_web_routes(*this);
  const std::string id = "/runs/([^/]+)";
  route("GET", "/health", [this](Ctx& c) { health(c); });
  route("GET", "/service-info", [this](Ctx& c) { service_info(c); });
  route("GET", "/metrics", [this](Ctx& c) { metrics(c); });
  route("GET", "/openapi.json", [this](Ctx& c) { openapi(c); });
  route("GET", "/schemas/([^/]+)", [this](Ctx& c) { schema(c); });
  route("POST", "/runs", [this](Ctx& c) { submit(c); });
  route("GET", "/runs", [this](Ctx& c) { list(c); });
  route("GET", id, [this](Ctx& c) { get_run(c); });
  route("DELETE", id, [this](Ctx& c) { delete_run(c); });
  route("POST", id + "/cancel", [this](Ctx& c) { cancel(c); });
  route("GET", id + "/history", [this](Ctx& c) { history(c); });
  route("GET", id + "/events", [this](Ctx& c) { events(c); });
  route("GET", id + "/result.h5", [this](Ctx& c) { result(c); });
  route("GET", id + "/result.xdmf", [this](Ctx& c) { result_xdmf(c); });
  route("GET", id + "/log", [this](Ctx& c) { log(c); });
}

void HttpApi::route(const std::string& method, const std::string& pattern, Handler h, bool open) {
  routes_.push_back({method, std::regex(pattern), std::move(h), open});
}

void HttpApi::install(httplib::Server& svr) {
  // A dedicated, larger pool: SSE listeners hold a thread each, and are bounded
  // below the pool size (--max-sse < --http-threads), so plain requests always have
  // threads left.
  const auto n = static_cast<std::size_t>(cfg_.http_threads);
  svr.new_task_queue = [n] { return new httplib::ThreadPool(n); };
  svr.set_payload_max_length(cfg_.max_body_bytes);
  svr.set_keep_alive_timeout(5);
  svr.set_read_timeout(30);
  svr.set_write_timeout(30);
  auto plain = [this](const std::string& m) {
    return [this, m](const httplib::Request& req, httplib::Response& res) { dispatch(m, req, res, nullptr); };
  };
  auto with_body = [this](const std::string& m) {
    return [this, m](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
      dispatch(m, req, res, &reader);
    };
  };
  svr.Get(".*", plain("GET"));
  svr.Options(".*", plain("OPTIONS"));
  svr.Post(".*", httplib::Server::HandlerWithContentReader(with_body("POST")));
  svr.Put(".*", httplib::Server::HandlerWithContentReader(with_body("PUT")));
  svr.Patch(".*", httplib::Server::HandlerWithContentReader(with_body("PATCH")));
  svr.Delete(".*", httplib::Server::HandlerWithContentReader(with_body("DELETE")));
  // httplib's own errors (malformed request line, headers too long, Content-Length
  // over the limit, ...) get a problem body too.
  svr.set_error_handler(httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    std::string detail = "the request could not be processed";
    // The connection layer cut the request (guarded_server.hpp); httplib saw a 400.
    if (const int cut = GuardedServer::request_cut_status()) {
      res.status = cut;
      res.set_header("Connection", "close");
    }
    if (res.status == 408) detail = "the request head did not arrive within --header-timeout";
    if (res.status == 431) detail = "the request head (request line and headers) is longer than --max-header-bytes";
    if (res.status == 413) detail = "the request body is larger than this server accepts";
    if (res.status == 400) detail = "the request is not valid HTTP";
    if (res.status == 414) detail = "the request URI is too long";
    write_problem(res, HttpError(res.status, detail));
    return httplib::Server::HandlerResponse::Handled;
  }));
  svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    std::string what = "unknown error";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    write_problem(res, HttpError(500, "internal error: " + what));
  });
  svr.set_logger([this](const httplib::Request&, const httplib::Response& res) { metrics_.count_request(res.status); });
}

void HttpApi::dispatch(const std::string& method, const httplib::Request& req, httplib::Response& res,
                       const httplib::ContentReader* reader) {
  std::smatch m;
  const std::string& path = req.path;
  bool body_consumed = false;  // set by the handler's context once it read the body
  try {
    // HEAD is routed as GET by httplib; OPTIONS answers Allow for known paths.
    std::set<std::string> allowed;
    const Route* hit = nullptr;
    for (const Route& r : routes_) {
      std::smatch mm;
      if (!std::regex_match(path, mm, r.pattern)) continue;
      allowed.insert(r.method);
      if (r.method == method && !hit) {
        hit = &r;
        m = mm;
      }
    }
    if (path != "/health" && !(hit && hit->open)) {
      // 401 before anything is revealed; 429 for an address that keeps trying wrong tokens.
      if (const int wait = throttle_.blocked_for(req.remote_addr))
        throw HttpError(429, "too many failed authentications from " + req.remote_addr + " (--auth-failures " +
                                 std::to_string(cfg_.auth_failures) + " a minute): try again in " +
                                 std::to_string(wait) + " s")
            .header("Retry-After", std::to_string(wait));
      Caller caller;
      try {
        caller = auth_.authenticate(req);
      } catch (const HttpError& e) {
        if (e.status() == 401 && req.has_header("Authorization")) throttle_.failed(req.remote_addr, e.detail());
        throw;
      }
      if (allowed.empty()) throw HttpError(404, "no such resource: " + path + " (see /openapi.json)");
      if (allowed.count("GET")) allowed.insert("HEAD");
      std::string allow;
      for (const auto& a : allowed) allow += (allow.empty() ? "" : ", ") + a;
      if (method == "OPTIONS") {
        res.status = 204;
        res.set_header("Allow", allow + ", OPTIONS");
        return;
      }
      if (!hit)
        throw HttpError(405, "method " + method + " is not allowed on " + path + " (allowed: " + allow + ")")
            .header("Allow", allow);
      Ctx c(req, res, reader, caller);
      c.match = m;
      struct Mark {
        Ctx& c;
        bool& out;
        ~Mark() { out = c.body_read; }
      } mark{c, body_consumed};
      hit->handler(c);
      return;
    }
    if (!hit) throw HttpError(405, "only GET is allowed on /health").header("Allow", "GET, HEAD");
    Ctx c(req, res, reader, Caller{});
    c.match = m;
    hit->handler(c);
  } catch (const HttpError& e) {
    // Drain (bounded) a body nobody read, so the client gets this answer rather
    // than a reset connection.
    if (reader && e.status() != 413 && !body_consumed) {
      Ctx c(req, res, reader, Caller{});
      try {
        read_body(c);
      } catch (...) {
      }
    }
    write_problem(res, e);
  } catch (const DbError& e) {
    write_problem(res, HttpError(500, std::string("the run store failed: ") + e.what()));
  } catch (const std::exception& e) {
    write_problem(res, HttpError(500, std::string("internal error: ") + e.what()));
  }
}

std::string HttpApi::read_body(Ctx& c) {
  if (!c.reader || c.body_read) return "";
  c.body_read = true;
  const std::size_t limit = cfg_.max_body_bytes;
  const std::string cl = c.req.get_header_value("Content-Length");
  // No length and not chunked: a request without a body (httplib would otherwise
  // read until the client closes the connection).
  const bool chunked = c.req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos;
  if (!chunked && (cl.empty() || cl == "0")) return "";
  std::string body;
  std::size_t total = 0;
  // Chunked bodies have no length up front: count as they arrive. Up to 8 x the
  // limit is read and dropped, so that the client is still listening when the 413
  // comes; past that the connection is cut.
  const bool ok = (*c.reader)([&](const char* data, std::size_t len) {
    total += len;
    if (total <= limit) body.append(data, len);
    return total <= 8 * limit;
  });
  const bool too_large = total > limit || (!cl.empty() && std::strtoull(cl.c_str(), nullptr, 10) > limit);
  if (too_large)
    throw HttpError(413, "the request body is larger than " + std::to_string(limit) +
                             " bytes (--max-body)")
        .header("Connection", "close");
  if (!ok && GuardedServer::request_cut_status() == 408)
    throw HttpError(408, "the request body did not arrive within --body-timeout").header("Connection", "close");
  if (!ok) throw HttpError(400, "the request body could not be read (malformed or interrupted transfer)");
  return body;
}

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
  if (with_spec) j["spec"] = json::parse(r.spec);
  return j;
}

void HttpApi::health(Ctx& c) { send_json(c.res, 200, {{"status", "ok"}}); }

void HttpApi::service_info(Ctx& c) {
  json kinds = run_kinds();
  json caller = {{"owner", c.caller.owner}, {"admin", c.caller.admin}};
  if (cfg_.max_disk_per_user)
    caller["disk_used_bytes"] = owner_disk_bytes(store_, fs::path(cfg_.data_dir) / "runs", c.caller.owner);
  json info = {{"service", "tube-dem"},
             {"version", TUBE_SERVER_VERSION},
             {"engine", {{"version", engine_.version}, {"git_revision", engine_.git_revision}}},
             {"run_kinds", kinds},
             {"auth", store_.token_count() > 0 ? "bearer-token" : "none (loopback only, owner 'local')"},
             {"caller", caller},
             {"workers", cfg_.workers},
             {"limits",
              {{"max_body_bytes", cfg_.max_body_bytes},
               {"max_shells", cfg_.max_shells},
               {"max_bodies", cfg_.max_bodies},
               {"max_queued_per_user", cfg_.max_queued_per_user},
               {"max_threads", cfg_.max_threads},
               {"max_sse_listeners", cfg_.max_sse}}},
             {"runs", store_.count_by_state()},
             {"executing", exec_.running()}};
  if (cfg_.max_disk_per_user) info["limits"]["max_disk_per_user_bytes"] = cfg_.max_disk_per_user;
  send_json(c.res, 200, info);
}

void HttpApi::metrics(Ctx& c) {
  Gauges g{store_.count_by_state(), exec_.running(), hub_.listeners()};
  c.res.set_content(metrics_.render(g), "text/plain; version=0.0.4; charset=utf-8");
}

void HttpApi::openapi(Ctx& c) { c.res.set_content(embedded_openapi(), "application/json"); }

void HttpApi::schema(Ctx& c) {
  const std::string kind = c.match[1];
  try {
    c.res.set_content(schema_text(kind), "application/schema+json");
  } catch (const std::out_of_range&) {
    json kinds = run_kinds();
    throw HttpError(404, "no run kind '" + kind + "'; the kinds are " + kinds.dump());
  }
}

void HttpApi::submit(Ctx& c) {
  const std::string body = read_body(c);
  const std::string ct = c.req.get_header_value("Content-Type");
  if (!is_json_media_type(ct))
    throw HttpError(415, "a run spec must be sent as application/json (got " +
                             (ct.empty() ? std::string("no Content-Type") : "'" + ct + "'") + ")");
  json doc;
  try {
    doc = json::parse(body);
  } catch (const json::parse_error& e) {
    throw HttpError(400, std::string("the body is not JSON: ") + e.what());
  }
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
  if (spec.kind == "scene") {
    if (static_cast<int>(spec.scene.shells.size()) > cfg_.max_shells)
      throw limit_error("/shells", "at most " + std::to_string(cfg_.max_shells) + " shells on this server (--max-shells)");
    if (static_cast<int>(spec.scene.bodies.size()) > cfg_.max_bodies)
      throw limit_error("/bodies", "at most " + std::to_string(cfg_.max_bodies) + " bodies on this server (--max-bodies)");
  }

  RunRecord rec;
  rec.id = new_run_id();
  rec.owner = c.caller.owner;
  rec.kind = spec.kind;
  rec.name = spec.name;
  rec.spec = res.dump();
  json engine_spec = res;
  if (spec.kind == "oedometer" && spec.oedometer.source == OedometerSpec::Source::run) {
    const std::string sid = spec.oedometer.sample_run;
    const std::string ptr = "/oedometer/sample/run";
    std::optional<RunRecord> s;
    if (looks_like_run_id(sid)) s = store_.get_run(sid);
    if (!s || !c.caller.may_see(s->owner))
      throw HttpError(422, "the spec is not valid", json::array({{{"pointer", ptr}, {"message", "no run with id '" + sid + "'"}}}));
    if (s->kind != "deposition")
      throw HttpError(422, "the spec is not valid",
                      json::array({{{"pointer", ptr}, {"message", "run " + sid + " is a " + s->kind + " run, not a deposition"}}}));
    const fs::path file = fs::path(exec_.run_dir(sid)) / "result.h5";
    if (s->state != "succeeded" || !fs::exists(file))
      throw HttpError(422, "the spec is not valid",
                      json::array({{{"pointer", ptr},
                                    {"message", "deposition run " + sid + " has not succeeded (state: " + s->state + ")"}}}));
    // The engine reads it by id too (dem run --runs-dir): its result.h5 keeps the
    // spec as the user wrote it, with no server path in it.
    rec.sample_run = sid;
  }
  rec.engine_spec = engine_spec.dump();
  const int per_run = std::max(1, cfg_.max_threads / std::max(1, cfg_.workers));
  rec.threads = spec.threads > 0 ? std::min(spec.threads, cfg_.max_threads) : per_run;
  rec.created_at = now_rfc3339();
  if (store_.count_unfinished(rec.owner) >= cfg_.max_queued_per_user)
    throw HttpError(429, "'" + rec.owner + "' has " + std::to_string(cfg_.max_queued_per_user) +
                             " runs queued or running already (--max-queued-per-user): wait for one to finish")
        .header("Retry-After", "60");
  if (cfg_.max_disk_per_user > 0) {
    // 507, not 429: waiting does not help, only deleting runs does (the quota is the
    // user's share of the server's storage).
    const std::uint64_t used = owner_disk_bytes(store_, fs::path(cfg_.data_dir) / "runs", rec.owner);
    if (used >= cfg_.max_disk_per_user)
      throw HttpError(507, "the runs of '" + rec.owner + "' hold " + human_bytes(used) + " of files, at or over " +
                               "this server's quota of " + human_bytes(cfg_.max_disk_per_user) +
                               " per user (--max-disk-per-user): delete finished runs (DELETE /runs/{id}) "
                               "to submit new ones");
  }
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
  if (c.req.has_param("limit")) {
    const std::string l = c.req.get_param_value("limit");
    char* end = nullptr;
    const long v = std::strtol(l.c_str(), &end, 10);
    if (l.empty() || *end || v < 1 || v > 1000)
      throw HttpError(400, "limit must be a whole number from 1 to 1000 (got '" + l + "')");
    q.limit = static_cast<int>(v);
  }
  if (c.req.has_param("page_token")) {
    const std::string t = c.req.get_param_value("page_token");
    char* end = nullptr;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (t.empty() || *end || v < 1) throw HttpError(400, "page_token '" + t + "' is not one this server gave");
    q.before_seq = v;
  }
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
  if (r.kind == "deposition") refuse_dependants();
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

void HttpApi::history(Ctx& c) {
  check_params(c.req, {"columns", "format"});
  const RunRecord r = visible_run(c, c.match[1]);
  std::vector<std::string> cols = json::parse(r.history_columns).get<std::vector<std::string>>();
  const bool known = !cols.empty();
  if (!known) cols = contract_columns(r.kind);
  std::string format = c.req.has_param("format") ? c.req.get_param_value("format") : "json";
  if (format != "json" && format != "csv")
    throw HttpError(400, "format must be json or csv (got '" + format + "')");
  std::vector<std::size_t> pick;
  std::vector<std::string> names;
  if (c.req.has_param("columns") && !c.req.get_param_value("columns").empty()) {
    std::vector<std::string> unknown;
    for (const std::string& name : split_commas(c.req.get_param_value("columns"))) {
      const auto it = std::find(cols.begin(), cols.end(), name);
      if (it == cols.end()) {
        unknown.push_back(name);
        continue;
      }
      pick.push_back(static_cast<std::size_t>(it - cols.begin()));
      names.push_back(name);
    }
    if (!unknown.empty())
      throw HttpError(400, "unknown history column(s) " + json(unknown).dump() + " for this " + r.kind +
                               " run; its columns are " + json(cols).dump());
  } else {
    for (std::size_t k = 0; k < cols.size(); ++k) pick.push_back(k);
    names = cols;
  }
  std::string out;
  const bool all = names == cols;
  if (format == "json") {
    out = "{\"columns\":" + json(names).dump() + ",\"rows\":[";
    bool first = true;
    store_.for_each_history_row(r.id, [&](const std::string& data) {
      if (!first) out += ',';
      first = false;
      if (all && known) {
        out += data;  // stored as the JSON array of every column already
        return;
      }
      const auto v = split_row(data);
      out += '[';
      for (std::size_t k = 0; k < pick.size(); ++k) {
        if (k) out += ',';
        out += pick[k] < v.size() ? v[pick[k]] : "null";
      }
      out += ']';
    });
    out += "]}";
    c.res.set_content(out, "application/json");
  } else {
    for (std::size_t k = 0; k < names.size(); ++k) out += (k ? "," : "") + names[k];
    out += "\n";
    store_.for_each_history_row(r.id, [&](const std::string& data) {
      const auto v = split_row(data);
      for (std::size_t k = 0; k < pick.size(); ++k) {
        if (k) out += ',';
        if (pick[k] < v.size() && v[pick[k]] != "null") out += v[pick[k]];
      }
      out += '\n';
    });
    c.res.set_header("Content-Disposition", "inline; filename=\"" + r.id + "-history.csv\"");
    c.res.set_content(out, "text/csv; charset=utf-8");
  }
}

void HttpApi::event_stream(Ctx& c, StreamPart first, StreamPart next) {
  if (!hub_.acquire(cfg_.max_sse))
    throw HttpError(503, "too many event streams are open (" + std::to_string(cfg_.max_sse) +
                             ", --max-sse): try again later")
        .header("Retry-After", "5");
  using clock = std::chrono::steady_clock;
  struct Stream {
    bool started = false;
    clock::time_point last_write;
  };
  auto st = std::make_shared<Stream>();
  const auto heartbeat = std::chrono::duration<double>(cfg_.heartbeat);
  c.res.set_header("Cache-Control", "no-cache");
  c.res.set_header("X-Accel-Buffering", "no");
  c.res.set_chunked_content_provider(
      "text/event-stream",
      [this, st, heartbeat, first = std::move(first), next = std::move(next)](std::size_t,
                                                                              httplib::DataSink& sink) {
        bool end = false;
        std::string out;
        if (!st->started) {
          st->started = true;
          out = first(&end);
        } else {
          out = next(&end);
          if (out.empty() && clock::now() - st->last_write >= heartbeat) out = ": heartbeat\n\n";
        }
        if (!out.empty()) {
          st->last_write = clock::now();
          if (!sink.write(out.data(), out.size())) return false;
        }
        if (end || hub_.stopping()) sink.done();
        return true;
      },
      [this](bool) { hub_.release(); });
}

void HttpApi::events(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  struct Cursor {
    std::uint64_t seq = 0;
    std::chrono::steady_clock::time_point last_check = std::chrono::steady_clock::now();
  };
  auto cur = std::make_shared<Cursor>();
  cur->seq = hub_.current_seq();  // before the store is read: nothing is missed
  const std::string id = r.id;
  auto state_event = [](const RunRecord& rr) {
    json j = {{"id", rr.id}, {"state", rr.state}, {"progress", rr.progress}};
    if (rr.error) j["error"] = *rr.error;
    return "event: state\ndata: " + j.dump() + "\n\n";
  };
  event_stream(
      c,
      [this, id, state_event](bool* end) -> std::string {
        const auto now = store_.get_run(id);
        if (!now) {
          *end = true;
          return {};
        }
        std::string first = "retry: 3000\n\n";
        if (now->progress_detail) first += "event: progress\ndata: " + *now->progress_detail + "\n\n";
        first += state_event(*now);  // last: a final state ends the stream
        *end = is_final_state(now->state);
        return first;
      },
      [this, cur, id, state_event](bool* end) {
        std::string out;
        for (const HubMessage& m : hub_.wait(id, cur->seq, std::chrono::milliseconds(500))) {
          cur->seq = m.seq;
          out += "id: " + std::to_string(m.seq) + "\nevent: " + m.event + "\ndata: " + m.data + "\n\n";
          *end = *end || m.final;
        }
        // Safety net: a state reached while the hub did not see it (deleted run,
        // or a message dropped past kKeep) is read from the store now and then.
        if (!*end && std::chrono::steady_clock::now() - cur->last_check > std::chrono::seconds(5)) {
          cur->last_check = std::chrono::steady_clock::now();
          const auto now = store_.get_run(id);
          if (!now || is_final_state(now->state)) {
            if (now) out += state_event(*now);
            *end = true;
          }
        }
        return out;
      });
}

void HttpApi::result(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  const fs::path file = fs::path(exec_.run_dir(r.id)) / "result.h5";
  if (r.state != "succeeded" || !fs::exists(file))
    throw HttpError(404, "run " + r.id + " has no result file" +
                             (r.state == "succeeded" ? std::string(" (it is missing from the data folder)")
                                                     : " yet: it is " + r.state));
  auto in = std::make_shared<std::ifstream>(file, std::ios::binary);
  if (!*in) throw HttpError(500, "cannot open the result file of run " + r.id);
  const std::size_t size = fs::file_size(file);
  c.res.set_header("Content-Disposition", "attachment; filename=\"" + r.id + ".h5\"");
  c.res.set_content_provider(size, "application/x-hdf5",
                             [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               std::vector<char> buf(std::min<std::size_t>(length, 1 << 16));
                               in->seekg(static_cast<std::streamoff>(offset));
                               in->read(buf.data(), static_cast<std::streamsize>(buf.size()));
                               const auto got = static_cast<std::size_t>(in->gcount());
                               if (got == 0) return false;
                               return sink.write(buf.data(), got);
                             });
}

// result.xdmf (engine/io/xdmf.hpp) names its HDF5 file `result.h5`, as it lies
// in the run folder; this route serves it for the name GET .../result.h5 suggests
// (Content-Disposition "<id>.h5"), so that the two downloads open together.
void HttpApi::result_xdmf(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  const fs::path file = fs::path(exec_.run_dir(r.id)) / "result.xdmf";
  if (r.state != "succeeded" || !fs::exists(file))
    throw HttpError(404, "run " + r.id + " has no XDMF file" +
                             (r.state == "succeeded"
                                  ? std::string(" (missing from the data folder, or the run predates result.xdmf)")
                                  : " yet: it is " + r.state));
  std::ifstream in(file, std::ios::binary);
  if (!in) throw HttpError(500, "cannot open the XDMF file of run " + r.id);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string from = ">result.h5:/", to = ">" + r.id + ".h5:/";
  std::string out;
  out.reserve(text.size() + text.size() / 8);
  for (std::size_t at = 0;;) {
    const std::size_t hit = text.find(from, at);
    out.append(text, at, hit == std::string::npos ? std::string::npos : hit - at);
    if (hit == std::string::npos) break;
    out += to;
    at = hit + from.size();
  }
  c.res.set_header("Content-Disposition", "attachment; filename=\"" + r.id + ".xdmf\"");
  c.res.set_content(out, "application/xml");
}

void HttpApi::log(Ctx& c) {
  const RunRecord r = visible_run(c, c.match[1]);
  std::ifstream in(fs::path(exec_.run_dir(r.id)) / "log", std::ios::binary);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  c.res.set_content(text, "text/plain; charset=utf-8");
}

}  // namespace tube::server
