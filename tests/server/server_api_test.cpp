// dem-server's HTTP surface against a real server process: every error code, auth
// between two users, many concurrent requests, SSE listeners, the OpenAPI document.
#include <gtest/gtest.h>

#include <atomic>
#include <set>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

void expect_problem_at(int line, const httplib::Result& r, int status, const std::string& detail_part = "") {
  SCOPED_TRACE("line " + std::to_string(line));
  ASSERT_TRUE(r) << "no response: " << httplib::to_string(r.error());
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << r->body;
  const json j = body_json(r);
  ASSERT_TRUE(j.is_object()) << r->body;
  EXPECT_EQ(j["status"], status);
  EXPECT_TRUE(j["title"].is_string());
  EXPECT_TRUE(j["detail"].is_string());
  if (!detail_part.empty()) {
    EXPECT_NE(j["detail"].get<std::string>().find(detail_part), std::string::npos) << j.dump();
  }
}

#define expect_problem(...) expect_problem_at(__LINE__, __VA_ARGS__)

}  // namespace

TEST(server_api, ErrorCodesAreProblemDocuments) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--max-body", "65536", "--max-shells", "10", "--max-queued-per-user", "2"});
  auto c = srv.client();
  expect_problem(c.Get("/nope"), 404, "/nope");
  expect_problem(c.Get("/runs/0123456789abcdef0123456789abcdef"), 404);
  expect_problem(c.Get("/runs/../../etc/passwd"), 404);
  expect_problem(c.Get("/schemas/tetrahedra"), 404, "tetrahedra");
  {
    auto r = c.Put("/runs", "{}", "application/json");
    expect_problem(r, 405);
    EXPECT_EQ(r->get_header_value("Allow"), "GET, HEAD, POST");
    expect_problem(c.Delete("/health"), 405);
  }
  expect_problem(c.Post("/runs", "{\"kind\": ", "application/json"), 400, "not JSON");
  expect_problem(c.Post("/runs", R"({"kind":"radial"})", "text/plain"), 415);
  expect_problem(c.Post("/runs", std::string(70000, ' ') + "{}", "application/json"), 413);
  // A chunked body has no length up front: it is counted as it arrives.
  {
    std::string req = "POST /runs HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                      "Transfer-Encoding: chunked\r\nConnection: close\r\n\r\n";
    const std::string chunk(16384, ' ');
    char size[16];
    std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
    const std::string head(size);
    for (int k = 0; k < 6; ++k) {
      req.append(head);
      req.append(chunk);
      req.append("\r\n");
    }
    req += "0\r\n\r\n";
    const std::string resp = raw_request(srv.port(), req);
    EXPECT_EQ(resp.rfind("HTTP/1.1 413", 0), 0u) << resp.substr(0, 300);
    EXPECT_NE(resp.find("application/problem+json"), std::string::npos);
  }
  // 422: every problem with its pointer.
  {
    auto r = post_json(c, "/runs", {{"kind", "radial"}, {"contact", {{"kn", -1}}}, {"bogus", 1}});
    expect_problem(r, 422);
    std::set<std::string> pointers;
    const json problem = body_json(r);
    for (const auto& e : problem["errors"]) pointers.insert(e["pointer"].get<std::string>());
    EXPECT_TRUE(pointers.count("/contact/kn")) << r->body;
    EXPECT_TRUE(pointers.count("/bogus") || pointers.count("")) << r->body;
  }
  {
    auto r = post_json(c, "/runs", oedometer_spec({{"file", "/etc/passwd"}}));
    expect_problem(r, 422);
    EXPECT_EQ(body_json(r)["errors"][0]["pointer"], "/oedometer/sample/file");
    r = post_json(c, "/runs", oedometer_spec({{"run", "0123456789abcdef0123456789abcdef"}}));
    expect_problem(r, 422);
    EXPECT_EQ(body_json(r)["errors"][0]["pointer"], "/oedometer/sample/run");
    // A server limit on a valid spec.
    json big = deposition_spec();
    big["deposition"]["clusters"] = 50;
    r = post_json(c, "/runs", big);
    expect_problem(r, 422);
    EXPECT_EQ(body_json(r)["errors"][0]["pointer"], "/deposition/clusters");
  }
  // Query parameters.
  expect_problem(c.Get("/runs?state=sleeping"), 400, "sleeping");
  expect_problem(c.Get("/runs?limit=0"), 400);
  expect_problem(c.Get("/runs?page_token=abc"), 400);
  // 429: the per-user queue (the long runs keep the single worker busy), 409s.
  const std::string a = submit(c, slow_radial_spec());
  const std::string b = submit(c, slow_radial_spec());
  {
    auto r = post_json(c, "/runs", radial_spec());
    expect_problem(r, 429);
    EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  }
  expect_problem(c.Delete(("/runs/" + b).c_str()), 409, "cancel it first");
  EXPECT_EQ(c.Post(("/runs/" + b + "/cancel").c_str())->status, 200);
  expect_problem(c.Post(("/runs/" + b + "/cancel").c_str()), 409, "finished");
  expect_problem(c.Get(("/runs/" + b + "/result.h5").c_str()), 404, "no result");
  expect_problem(c.Get(("/runs/" + b + "/result.xdmf").c_str()), 404, "no XDMF file yet");
  expect_problem(c.Get(("/runs/" + a + "/history?columns=step,nonsense").c_str()), 400, "nonsense");
  expect_problem(c.Get(("/runs/" + a + "/history?format=xml").c_str()), 400);
  EXPECT_EQ(c.Post(("/runs/" + a + "/cancel").c_str())->status, 202);
  wait_state(c, a, {"canceled"});
  EXPECT_EQ(c.Delete(("/runs/" + b).c_str())->status, 204);
  expect_problem(c.Get(("/runs/" + b).c_str()), 404);
  // The service documents.
  EXPECT_EQ(c.Get("/health")->status, 200);
  auto info = body_json(c.Get("/service-info"));
  EXPECT_EQ(info["limits"]["max_shells"], 10);
  EXPECT_FALSE(info["engine"]["git_revision"].get<std::string>().empty()) << info.dump();
  EXPECT_EQ(info["runs"]["canceled"], 1);
  auto schema = c.Get("/schemas/radial");
  EXPECT_EQ(schema->status, 200);
  EXPECT_TRUE(body_json(schema).is_object());
  auto m = c.Get("/metrics");
  EXPECT_NE(m->body.find("tube_runs{state=\"canceled\"} 1"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("tube_http_requests_total{code=\"422\"}"), std::string::npos) << m->body;
  EXPECT_NE(m->body.find("tube_queue_depth 0"), std::string::npos) << m->body;
}

TEST(server_api, RefusesToListenBeyondLoopbackWithoutTokens) {
  TempDir dir;
  const auto r = run_server_command({"--data", (dir.path() / "d").string(), "--host", "0.0.0.0", "--port",
                                     std::to_string(free_port())},
                                    dir.path());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("without API tokens"), std::string::npos) << r.err;
  const auto bad = run_server_command({"--workers", "zero"}, dir.path());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("--workers"), std::string::npos) << bad.err;
}

TEST(server_api, TwoUsersCannotSeeEachOthersRuns) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const auto ann = run_server_command({"token", "add", "ann", "--data", data.string()}, dir.path());
  const auto bob = run_server_command({"token", "add", "bob", "--data", data.string()}, dir.path());
  const auto boss = run_server_command({"token", "add", "boss", "--admin", "--data", data.string()}, dir.path());
  ASSERT_EQ(ann.code, 0) << ann.err;
  const std::string ta = ann.out.substr(0, ann.out.find('\n')), tb = bob.out.substr(0, bob.out.find('\n')),
                    tadm = boss.out.substr(0, boss.out.find('\n'));
  EXPECT_EQ(ta.size(), 68u);  // tdm_ + 256 bits in hex
  EXPECT_EQ(read_text(data / "server.db").find(ta), std::string::npos);  // only the hash is kept
  Server srv(data);
  auto anon = srv.client();
  EXPECT_EQ(anon.Get("/health")->status, 200);
  {
    auto r = anon.Get("/runs");
    expect_problem(r, 401);
    EXPECT_NE(r->get_header_value("WWW-Authenticate").find("Bearer"), std::string::npos);
    expect_problem(srv.client("tdm_wrong").Get("/service-info"), 401, "not valid");
    expect_problem(anon.Get("/nope"), 401);  // nothing about routes without a token
  }
  auto ca = srv.client(ta), cb = srv.client(tb), cadm = srv.client(tadm);
  const std::string id = submit(ca, radial_spec());
  wait_state(ca, id, {"succeeded"});
  expect_problem(cb.Get(("/runs/" + id).c_str()), 404);
  expect_problem(cb.Get(("/runs/" + id + "/history").c_str()), 404);
  expect_problem(cb.Post(("/runs/" + id + "/cancel").c_str()), 404);
  expect_problem(cb.Delete(("/runs/" + id).c_str()), 404);
  expect_problem(cb.Get(("/runs/" + id + "/result.h5").c_str()), 404);
  EXPECT_EQ(body_json(cb.Get("/runs"))["runs"].size(), 0u);
  EXPECT_EQ(body_json(ca.Get("/runs"))["runs"].size(), 1u);
  EXPECT_EQ(body_json(ca.Get(("/runs/" + id).c_str()))["owner"], "ann");
  EXPECT_EQ(body_json(cadm.Get("/runs"))["runs"].size(), 1u);  // an admin sees every run
  // bob cannot start an oedometer on ann's deposition either (it is not his).
  auto r = post_json(cb, "/runs", oedometer_spec({{"run", id}}));
  expect_problem(r, 422);
}

TEST(server_api, ManyConcurrentRequestsAllAnswered) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c0 = srv.client();
  const std::string id = submit(c0, radial_spec());
  wait_state(c0, id, {"succeeded"});
  constexpr int kThreads = 8, kPerThread = 50;
  std::atomic<int> ok{0}, bad{0};
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      auto c = srv.client();
      for (int k = 0; k < kPerThread; ++k) {
        auto r = [&] {
          switch ((t + k) % 5) {
            case 0: return c.Get("/runs");
            case 1: return c.Get(("/runs/" + id).c_str());
            case 2: return c.Get(("/runs/" + id + "/history?columns=step,plate_force").c_str());
            case 3: return c.Get("/service-info");
            default: return c.Get("/metrics");
          }
        }();
        (r && r->status == 200 ? ok : bad)++;
      }
    });
  }
  for (auto& th : threads) th.join();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(ok.load(), kThreads * kPerThread);
  std::cout << "[ measured ] " << kThreads * kPerThread << " requests from " << kThreads << " threads in " << s
            << " s (" << kThreads * kPerThread / s << " requests/s)\n";
}

TEST(server_api, FiftySseListenersDoNotStarveOtherRequests) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--max-sse", "50", "--heartbeat", "0.5"});
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  wait_state(c, id, {"running"});
  constexpr int kListeners = 50;
  std::atomic<int> opened{0}, closed_after_final{0}, with_progress{0}, heartbeats{0};
  std::vector<std::thread> listeners;
  for (int k = 0; k < kListeners; ++k) {
    listeners.emplace_back([&] {
      auto lc = srv.client();
      lc.set_read_timeout(60, 0);
      std::string seen;
      bool counted = false;
      auto r = lc.Get(("/runs/" + id + "/events").c_str(), [&](const char* d, size_t n) {
        if (!counted) opened++, counted = true;
        seen.append(d, n);
        return true;
      });
      if (r && r->status == 200 && seen.find("\"state\":\"canceled\"") != std::string::npos) closed_after_final++;
      if (seen.find("event: progress") != std::string::npos) with_progress++;
      if (seen.find(": heartbeat") != std::string::npos) heartbeats++;
    });
  }
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (opened.load() < kListeners && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(20ms);
  EXPECT_EQ(opened.load(), kListeners);
  // While they all listen, plain requests are answered at once.
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 20; ++k) ASSERT_EQ(c.Get(("/runs/" + id).c_str())->status, 200);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(ms, 2000);
  std::cout << "[ measured ] 20 GETs with " << kListeners << " SSE listeners open: " << ms << " ms\n";
  // Past --max-sse: 503, never a hang.
  {
    std::vector<std::thread> extra;
    std::atomic<int> busy{0};
    for (int k = 0; k < 12; ++k)
      extra.emplace_back([&] {
        auto ec = srv.client();
        ec.set_read_timeout(3, 0);  // a stream that opened after all would end here
        auto r = ec.Get(("/runs/" + id + "/events").c_str());
        if (r && r->status == 503 && !r->get_header_value("Retry-After").empty()) busy++;
      });
    for (auto& t : extra) t.join();
    EXPECT_EQ(busy.load(), 12);
  }
  std::this_thread::sleep_for(1s);  // a heartbeat or progress on every stream
  EXPECT_EQ(c.Post(("/runs/" + id + "/cancel").c_str())->status, 202);
  for (auto& t : listeners) t.join();
  EXPECT_EQ(closed_after_final.load(), kListeners);  // every stream ended after the final state
  EXPECT_GT(with_progress.load() + heartbeats.load(), 0);
}

TEST(server_api, OpenApiDocumentValidates) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  auto r = c.Get("/openapi.json");
  ASSERT_EQ(r->status, 200);
  const json doc = body_json(r);
  ASSERT_TRUE(doc.is_object());
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 2), "3.");
  for (const char* p : {"/health", "/service-info", "/metrics", "/openapi.json", "/schemas/{kind}", "/runs", "/runs/{id}",
                        "/runs/{id}/cancel", "/runs/{id}/history", "/runs/{id}/events", "/runs/{id}/result.h5",
                        "/runs/{id}/result.xdmf", "/runs/{id}/log", "/campaigns", "/campaigns/{id}",
                        "/campaigns/{id}/cancel", "/campaigns/{id}/table", "/campaigns/{id}/stats",
                        "/campaigns/{id}/history", "/quantities", "/run-kinds"})
    EXPECT_TRUE(doc["paths"].contains(p)) << p;
  std::ofstream(dir.path() / "openapi.json") << r->body;
  // The validator comes from the npm registry into the build folder once.
  const fs::path tools = fs::path(TUBE_BIN_DIR).parent_path() / "openapi-validator";
  const fs::path pkg = tools / "node_modules" / "@apidevtools" / "swagger-parser";
  if (!fs::exists(pkg)) {
    fs::create_directories(tools);
    const std::string cmd = "cd '" + tools.string() +
                            "' && npm install --no-audit --no-fund --silent @apidevtools/swagger-parser@10 "
                            ">npm.log 2>&1";
    if (std::system(cmd.c_str()) != 0 || !fs::exists(pkg)) {
      const std::string log = read_text(tools / "npm.log");
      if (log.find("ENOTFOUND") != std::string::npos || log.find("EAI_AGAIN") != std::string::npos ||
          log.find("ECONNREFUSED") != std::string::npos || log.find("ETIMEDOUT") != std::string::npos ||
          std::system("command -v npm >/dev/null 2>&1") != 0)
        GTEST_SKIP() << "npm registry unreachable (or no npm): the OpenAPI document was not validated\n" << log;
      FAIL() << "npm install of the validator failed:\n" << log;
    }
  }
  std::ofstream(tools / "validate.js")
      << "const SwaggerParser = require('@apidevtools/swagger-parser');\n"
         "SwaggerParser.validate(process.argv[2]).then(api => { console.log('valid', api.info.title); })\n"
         "  .catch(err => { console.error(err.message); process.exit(1); });\n";
  const fs::path out = dir.path() / "validate.out";
  const std::string cmd = "cd '" + tools.string() + "' && node validate.js '" + (dir.path() / "openapi.json").string() +
                          "' >'" + out.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(rc, 0) << read_text(out);
}
