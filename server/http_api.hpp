// The REST API of DESIGN.md section 6 on cpp-httplib.
//
// Routing is our own table (method + path pattern) behind one catch-all handler per
// HTTP method, so that an unknown path is a 404 and a known path with another
// method a 405 with its Allow header, both as problem+json, and every request goes
// through the same authentication, body limit and error mapping.
//
// The class in three files: http_api.cpp (the route table, dispatch, bodies, event
// streams, the service routes), http_api_runs.cpp (submit and admission, list, get,
// cancel, delete), http_api_outputs.cpp (history, events, result files, log).
#pragma once

#include <functional>
#include <regex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "auth.hpp"
#include "auth_throttle.hpp"
#include "config.hpp"
#include "executor.hpp"
#include "metrics.hpp"
#include "sse.hpp"
#include "store.hpp"

namespace httplib {
class Server;
struct Request;
struct Response;
class ContentReader;
}  // namespace httplib

namespace tube::server {

struct EngineInfo {
  std::string path;
  std::string version;       // `dem version`, e.g. "0.1.0 (git b54d132)"
  std::string git_revision;  // "b54d132", "" when unknown
};

class HttpApi {
 public:
  HttpApi(Store& store, Executor& exec, EventHub& hub, Metrics& metrics, const ServerConfig& cfg,
          EngineInfo engine);
  // Registers the routes, limits, error handler and request counting on `svr`.
  void install(httplib::Server& svr);

  // Public for the tests: the JSON of a run as GET /runs/{id} answers it.
  static nlohmann::json run_json(const RunRecord& r, bool with_spec = true);

 private:
  struct Ctx {
    Ctx(const httplib::Request& rq, httplib::Response& rs, const httplib::ContentReader* rd, Caller who)
        : req(rq), res(rs), reader(rd), caller(std::move(who)) {}
    const httplib::Request& req;
    httplib::Response& res;
    const httplib::ContentReader* reader;
    Caller caller;
    std::smatch match;
    bool body_read = false;  // the reader may be used once
  };
  using Handler = std::function<void(Ctx&)>;
  struct Route {
    std::string method;
    std::regex pattern;
    Handler handler;
    bool open = false;  // no token needed: the web page's files (add_web_routes)
  };
  void route(const std::string& method, const std::string& pattern, Handler h, bool open = false);
  friend void add_web_routes(HttpApi& api);  // web.cpp: the page, snapshots, /events
  friend void add_campaign_routes(HttpApi& api);  // campaigns.cpp: /campaigns
  void dispatch(const std::string& method, const httplib::Request& req, httplib::Response& res,
                const httplib::ContentReader* reader);
  std::string read_body(Ctx& c);
  RunRecord visible_run(Ctx& c, const std::string& id);
  // The run a spec document makes, not yet stored: validated (422 with each error's
  // pointer), within this server's limits (422), its sample run resolved. A sample
  // run named `pending_sample` is taken as a run about to be stored with it (a
  // campaign's first stage): the new run then waits in the queue until it succeeds.
  // Checked by the engine too (`dem validate`, engine_check.hpp). `dry_run`: filled
  // with POST /runs?dry_run=1's answer (the resolved spec, bodies, the estimate).
  RunRecord prepare_run(const nlohmann::json& doc, const Caller& caller, const std::string& pending_sample = "",
                        nlohmann::json* dry_run = nullptr);
  // 507 when the owner's run files are at or over --max-disk-per-user.
  void check_disk_quota(const std::string& owner);
  // Answers with a Server-Sent Events stream: takes a listener slot (503 past
  // --max-sse), then writes first() once and next() again and again (next waits
  // on the hub, up to ~0.5 s, for something to say); either sets *end to close
  // the stream. A heartbeat comment goes out after --heartbeat seconds without a
  // write; the slot is released when the connection closes.
  using StreamPart = std::function<std::string(bool* end)>;
  void event_stream(Ctx& c, StreamPart first, StreamPart next);

  void health(Ctx& c);
  void service_info(Ctx& c);
  void metrics(Ctx& c);
  void openapi(Ctx& c);
  void schema(Ctx& c);
  void submit(Ctx& c);
  void list(Ctx& c);
  void get_run(Ctx& c);
  void delete_run(Ctx& c);
  void cancel(Ctx& c);
  void history(Ctx& c);
  void events(Ctx& c);
  void result(Ctx& c);
  void result_xdmf(Ctx& c);
  void log(Ctx& c);

  Store& store_;
  Executor& exec_;
  EventHub& hub_;
  Metrics& metrics_;
  ServerConfig cfg_;
  EngineInfo engine_;
  Auth auth_;
  AuthThrottle throttle_;
  std::vector<Route> routes_;
};

}  // namespace tube::server
