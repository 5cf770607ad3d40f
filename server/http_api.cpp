#include "http_api.hpp"

// Before httplib.h: it brings <resolv.h>, whose `_res` macro breaks Eigen (spec/).
#include "spec/parse.hpp"

#include <httplib.h>

#include <chrono>
#include <memory>
#include <set>

#include "campaigns.hpp"
#include "embedded.hpp"
#include "guarded_server.hpp"
#include "http_request.hpp"
#include "problem.hpp"
#include "quantities.hpp"
#include "run_kinds_json.hpp"
#include "retention.hpp"
#include "web.hpp"

namespace tube::server {

namespace fs = std::filesystem;
using nlohmann::json;

HttpApi::HttpApi(Store& store, Executor& exec, EventHub& hub, Metrics& counters, const ServerConfig& cfg,
                 EngineInfo engine)
    : store_(store), exec_(exec), hub_(hub), metrics_(counters), cfg_(cfg), engine_(std::move(engine)),
      auth_(store), throttle_(cfg.auth_failures) {
  add_web_routes(*this);
  add_campaign_routes(*this);
  const std::string id = "/runs/([^/]+)";
  route("GET", "/health", [this](Ctx& c) { health(c); });
  route("GET", "/service-info", [this](Ctx& c) { service_info(c); });
  route("GET", "/metrics", [this](Ctx& c) { metrics(c); });
  route("GET", "/openapi.json", [this](Ctx& c) { openapi(c); });
  route("GET", "/schemas/([^/]+)", [this](Ctx& c) { schema(c); });
  route("GET", "/quantities", [](Ctx& c) { c.res.set_content(quantities_json(), "application/json"); });
  route("GET", "/run-kinds", [](Ctx& c) { c.res.set_content(run_kinds_json(), "application/json"); });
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

void HttpApi::health(Ctx& c) { send_json(c.res, 200, json{{"status", "ok"}}); }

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
             {"launcher", exec_.launcher_name()},
             {"limits",
              {{"max_body_bytes", cfg_.max_body_bytes},
               {"max_shells", cfg_.max_shells},
               {"max_bodies", cfg_.max_bodies},
               {"max_queued_per_user", cfg_.max_queued_per_user},
               {"max_campaign_members", cfg_.max_campaign_members},
               {"max_threads", cfg_.max_threads},
               {"max_sse_listeners", cfg_.max_sse}}},
             {"runs", store_.count_by_state()},
             {"executing", exec_.running()}};
  if (cfg_.max_disk_per_user) info["limits"]["max_disk_per_user_bytes"] = cfg_.max_disk_per_user;
  send_json(c.res, 200, info);
}

void HttpApi::metrics(Ctx& c) {
  Gauges g{store_.count_by_state(), exec_.running(), hub_.listeners(),
           store_.count_by_launcher_state(exec_.launcher_name())};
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

}  // namespace tube::server
