// dem-server's web surface (issue 6) against a real server: the static files of the
// page (content types, validators, no way out of the web root, a clear 503 without
// it), the snapshot and shape JSON of the 3-D view with its errors, and the
// all-runs event stream of the run list.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <mutex>
#include <functional>
#include <set>

#include "server_util.hpp"
#include "web.hpp"

using namespace tube::server_test;

namespace {

// GET `target` sent exactly as written (httplib's client would encode it).
std::string raw_get(int port, const std::string& target) {
  std::string req = "GET ";  // appends: GCC 12 warns falsely on "literal" + std::string chains
  req.append(target).append(" HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  return raw_request(port, req);
}

int status_of(const std::string& response) {
  return response.size() > 12 ? std::atoi(response.c_str() + 9) : -1;
}

// A small web root: index.html, an app file, a vendored file, and a secret beside it.
struct WebRootFixture {
  TempDir dir;
  fs::path root = dir.path() / "web";
  WebRootFixture() {
    fs::create_directories(root / "vendor" / "lib");
    std::ofstream(root / "index.html") << "<!doctype html><title>t</title>";
    std::ofstream(root / "app.js") << "export const x = 1;\n";
    std::ofstream(root / "style.css") << "body{}\n";
    std::ofstream(root / "vendor" / "lib" / "LICENSE") << "MIT\n";
    std::ofstream(root / "vendor" / "lib" / "lib.js") << "export default 2;\n";
    std::ofstream(dir.path() / "secret.txt") << "TOP-SECRET-CONTENT";
  }
};

json get_json(httplib::Client& c, const std::string& path, int expect = 200) {
  auto r = c.Get(path.c_str());
  EXPECT_TRUE(r) << path;
  if (!r) return nullptr;
  EXPECT_EQ(r->status, expect) << path << ": " << r->body;
  return body_json(r);
}

void expect_problem(const httplib::Result& r, int status, const std::string& part = "") {
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << r->body;
  if (!part.empty()) {
    EXPECT_NE(body_json(r)["detail"].get<std::string>().find(part), std::string::npos) << r->body;
  }
}

std::string token_for(const std::string& name, const fs::path& data, const fs::path& tmp) {
  const auto out = run_server_command({"token", "add", name, "--data", data.string()}, tmp);
  EXPECT_EQ(out.code, 0) << out.err;
  return out.out.substr(0, out.out.find('\n'));
}

}  // namespace

TEST(server_web, ContentTypesAndSafePaths) {
  EXPECT_EQ(tube::server::web_content_type("a/app.js"), "text/javascript; charset=utf-8");
  EXPECT_EQ(tube::server::web_content_type("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(tube::server::web_content_type("x.CSS"), "text/css; charset=utf-8");
  EXPECT_EQ(tube::server::web_content_type("vendor/three/LICENSE"), "text/plain; charset=utf-8");
  EXPECT_EQ(tube::server::web_content_type("blob.bin"), "application/octet-stream");
  for (const char* ok : {"app.js", "vendor/three/three.module.js", "a.b/c..d"})
    EXPECT_TRUE(tube::server::web_path_is_safe(ok)) << ok;
  for (const char* bad : {"", "/etc/passwd", "..", "../x", "a/../../x", "a/./b", "a//b", "a/", "a\\..\\b"})
    EXPECT_FALSE(tube::server::web_path_is_safe(bad)) << bad;
  EXPECT_FALSE(tube::server::web_path_is_safe(std::string("a\0b", 3)));
}

TEST(server_web, ServesThePageWithTypesAndValidators) {
  WebRootFixture w;
  Server srv(w.dir.path() / "data", {"--web-root", w.root.string()});
  auto c = srv.client();
  auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(r->body, "<!doctype html><title>t</title>");
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-cache");
  EXPECT_EQ(r->get_header_value("X-Content-Type-Options"), "nosniff");
  const std::string etag = r->get_header_value("ETag");
  ASSERT_FALSE(etag.empty());
  auto again = c.Get("/", {{"If-None-Match", etag}});
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
  auto js = c.Get("/static/app.js");
  EXPECT_EQ(js->status, 200);
  EXPECT_EQ(js->get_header_value("Content-Type"), "text/javascript; charset=utf-8");  // module scripts need it
  EXPECT_EQ(c.Get("/static/style.css")->get_header_value("Content-Type"), "text/css; charset=utf-8");
  auto lic = c.Get("/static/vendor/lib/LICENSE");
  EXPECT_EQ(lic->status, 200);
  EXPECT_EQ(lic->get_header_value("Content-Type"), "text/plain; charset=utf-8");
  EXPECT_EQ(lic->get_header_value("Cache-Control"), "public, max-age=86400");
  EXPECT_EQ(c.Head("/static/app.js")->status, 200);
  expect_problem(c.Get("/static/nope.js"), 404);
  expect_problem(c.Get("/static/vendor"), 404);  // a folder is no file
  auto post = c.Post("/", "x", "text/plain");
  expect_problem(post, 405);
  EXPECT_EQ(post->get_header_value("Allow"), "GET, HEAD");
  // The API keeps its routes and answers beside the page.
  EXPECT_EQ(get_json(c, "/runs")["runs"].size(), 0u);
  expect_problem(c.Get("/nope"), 404);
}

TEST(server_web, NoPathLeavesTheWebRoot) {
  WebRootFixture w;
  Server srv(w.dir.path() / "data", {"--web-root", w.root.string()});
  for (const std::string t :
       {"/static/../secret.txt", "/static/%2e%2e/secret.txt", "/static/%2E%2E/secret.txt", "/static/..%2fsecret.txt",
        "/static/..%2Fsecret.txt", "/static/%2e%2e%2fsecret.txt", "/static/vendor/../../secret.txt",
        "/static/vendor/%2e%2e/%2e%2e/secret.txt", "/static/.%2e/secret.txt", "/static/%252e%252e/secret.txt",
        "/static/..%5csecret.txt", "/static//etc/passwd", "/static/%2fetc%2fpasswd", "/static/vendor/lib/../../../secret.txt",
        "/static/./../secret.txt", "/static/%00../secret.txt", "/static/../data/server.db", "/../secret.txt",
        "/static/..;/secret.txt"}) {
    const std::string resp = raw_get(srv.port(), t);
    EXPECT_NE(status_of(resp), 200) << t << "\n" << resp.substr(0, 200);
    EXPECT_EQ(resp.find("TOP-SECRET-CONTENT"), std::string::npos) << t;
    EXPECT_EQ(resp.find("SQLite format"), std::string::npos) << t;
  }
  EXPECT_EQ(status_of(raw_get(srv.port(), "/static/vendor/lib/lib.js")), 200);  // the control
  EXPECT_EQ(status_of(raw_get(srv.port(), "/static/vendor/lib/%6cib.js")), 200);  // encoded, still inside
}

TEST(server_web, WithoutAWebRootTheApiStillWorks) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--web-root", (dir.path() / "missing").string()});
  auto c = srv.client();
  auto r = c.Get("/");
  expect_problem(r, 503, "not installed");
  EXPECT_NE(body_json(r)["detail"].get<std::string>().find("--web-root"), std::string::npos);
  expect_problem(c.Get("/static/app.js"), 503);
  EXPECT_EQ(c.Get("/health")->status, 200);
  EXPECT_EQ(get_json(c, "/runs")["runs"].size(), 0u);
  EXPECT_NE(srv.log().find("no web page at"), std::string::npos) << srv.log();
}

TEST(server_web, ThePageNeedsNoTokenTheApiDoes) {
  WebRootFixture w;
  const fs::path data = w.dir.path() / "data";
  const std::string ann = token_for("ann", data, w.dir.path());
  Server srv(data, {"--web-root", w.root.string()});
  auto anon = srv.client();
  EXPECT_EQ(anon.Get("/")->status, 200);
  EXPECT_EQ(anon.Get("/static/app.js")->status, 200);
  expect_problem(anon.Get("/runs"), 401);
  expect_problem(anon.Get("/events"), 401);
  expect_problem(anon.Get("/runs/r_x/snapshots"), 401);
  EXPECT_EQ(srv.client(ann).Get("/runs")->status, 200);
}

TEST(server_web, TheBuiltPageIsTheDefaultWebRoot) {
  // bin/../share/tube-dem/web, filled by the build (server/web/web.cmake).
  const fs::path root = fs::path(TUBE_BIN_DIR).parent_path() / "share" / "tube-dem" / "web";
  if (!fs::exists(root / "index.html")) GTEST_SKIP() << "the web page is not built (TUBE_WEB=OFF)";
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  auto r = c.Get("/");
  ASSERT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("importmap"), std::string::npos);
  for (const char* f : {"/static/app.js", "/static/vendor/three/three.module.js", "/static/vendor/three/three.core.js",
                        "/static/vendor/three/addons/controls/OrbitControls.js", "/static/vendor/uplot/uPlot.esm.js",
                        "/static/vendor/three/LICENSE", "/static/vendor/uplot/LICENSE"}) {
    auto f_r = c.Get(f);
    ASSERT_TRUE(f_r) << f;
    EXPECT_EQ(f_r->status, 200) << f;
  }
  // Every static file index.html names is there.
  std::size_t at = 0;
  while ((at = r->body.find("/static/", at)) != std::string::npos) {
    const std::size_t end = r->body.find_first_of("\"'", at);
    const std::string path = r->body.substr(at, end - at);
    if (path.back() != '/') {
      auto x = c.Get(path.c_str());
      EXPECT_TRUE(x && x->status == 200) << path;
    }
    at = end;
  }
}

TEST(server_web, SnapshotsAndShapesOfADeposition) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  json spec = deposition_spec();
  spec["output"]["snapshot_every"] = 0.05;
  const std::string id = submit(c, spec);
  // Before the result exists: a 404 that says why.
  expect_problem(c.Get(("/runs/" + id + "/snapshots").c_str()), 404, "yet");
  const json run = wait_state(c, id, {"succeeded", "failed"});
  ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
  const json list = get_json(c, "/runs/" + id + "/snapshots");
  ASSERT_TRUE(list["snapshots"].is_array());
  ASSERT_GE(list["snapshots"].size(), 2u) << list.dump();
  EXPECT_EQ(list["snapshots"].back()["index"], "final");
  EXPECT_EQ(list["snapshots"][0]["index"], 0);
  const int n = list["bodies"];
  EXPECT_EQ(n, 2 * 12);  // two shells of 12 sectors
  double last_t = -1;
  for (const auto& s : list["snapshots"]) {
    EXPECT_GE(s["time"].get<double>(), last_t);
    last_t = s["time"];
    EXPECT_TRUE(s["step"].is_number_integer());
  }
  for (const std::string which : {"0", "final"}) {
    const json s = get_json(c, "/runs/" + id + "/snapshots/" + which);
    ASSERT_TRUE(s.is_object());
    EXPECT_EQ(s["bodies"], n);
    ASSERT_EQ(s["position"].size(), 3u * n);
    ASSERT_EQ(s["orientation"].size(), 4u * n);
    EXPECT_EQ(s["cluster"].size(), static_cast<std::size_t>(n));
    EXPECT_EQ(s["broken"].size(), static_cast<std::size_t>(n));
    EXPECT_EQ(s["fragment"].size(), static_cast<std::size_t>(n));
    EXPECT_EQ(s["clusters"], 2);
    EXPECT_EQ(s["clusters_broken"], 0);  // a deposition breaks nothing
    for (int b = 0; b < n; ++b) {
      double q2 = 0;
      for (int k = 0; k < 4; ++k) q2 += std::pow(s["orientation"][4 * b + k].get<double>(), 2);
      EXPECT_NEAR(q2, 1.0, 1e-5);
      EXPECT_EQ(s["broken"][b], 0);
    }
    std::set<std::int64_t> fragments(s["fragment"].begin(), s["fragment"].end());
    EXPECT_EQ(fragments.size(), 2u);  // each shell one piece
  }
  const json sh = get_json(c, "/runs/" + id + "/shapes");
  ASSERT_GE(sh["shapes"].size(), 1u);
  ASSERT_EQ(sh["body_shape"].size(), static_cast<std::size_t>(n));
  ASSERT_EQ(sh["body_cluster"].size(), static_cast<std::size_t>(n));
  for (const auto& shape : sh["shapes"]) {
    EXPECT_GT(shape["radius"].get<double>(), 0);
    const std::size_t nv = shape["vertices"].size();
    ASSERT_EQ(nv % 3, 0u);
    ASSERT_GE(shape["faces"].size(), 4u);
    for (const auto& f : shape["faces"]) {
      EXPECT_GE(f.size(), 3u);
      for (const auto& v : f) EXPECT_LT(v.get<std::size_t>(), nv / 3);
    }
  }
  EXPECT_EQ(c.Get(("/runs/" + id + "/shapes").c_str())->get_header_value("Cache-Control"), "private, max-age=3600");
  // Errors: unknown snapshot, not a number, unknown run.
  expect_problem(c.Get(("/runs/" + id + "/snapshots/999").c_str()), 404, "no snapshot '999'");
  expect_problem(c.Get(("/runs/" + id + "/snapshots/abc").c_str()), 404, "no snapshot 'abc'");
  expect_problem(c.Get(("/runs/" + id + "/snapshots/-1").c_str()), 404);
  expect_problem(c.Get("/runs/r_nope/snapshots"), 404);
  expect_problem(c.Get("/runs/r_nope/snapshots/0"), 404);
  expect_problem(c.Get("/runs/r_nope/shapes"), 404);
  expect_problem(c.Post(("/runs/" + id + "/snapshots").c_str(), "", "application/json"), 405);
}

TEST(server_web, ARadialRunsFinalStateIsBrokenIntoItsFragments) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string id = submit(c, long_radial_spec());
  const json run = wait_state(c, id, {"succeeded", "failed"}, 180s);
  ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
  const json s = get_json(c, "/runs/" + id + "/snapshots/final");
  ASSERT_TRUE(s.is_object());
  EXPECT_EQ(s["bodies"], 12);
  EXPECT_EQ(s["clusters"], 1);
  EXPECT_EQ(s["clusters_broken"], 1);
  for (const auto& b : s["broken"]) EXPECT_EQ(b, 1);
  std::set<std::int64_t> fragments(s["fragment"].begin(), s["fragment"].end());
  EXPECT_EQ(static_cast<int>(fragments.size()), run["summary"]["fragments"].get<int>()) << run["summary"].dump();
}

// Listens to GET /events in a thread, keeping each event as (name, data).
class EventLog {
 public:
  EventLog(const Server& srv, const std::string& token) : client_(srv.client(token)) {
    client_.set_read_timeout(60, 0);
    thread_ = std::thread([this] {
      client_.Get("/events", [this](const char* d, size_t len) {
        std::lock_guard lock(m_);
        buf_.append(d, len);
        std::size_t cut;
        while ((cut = buf_.find("\n\n")) != std::string::npos) {
          std::string name, data;
          std::istringstream in(buf_.substr(0, cut));
          for (std::string line; std::getline(in, line);) {
            if (line.rfind("event: ", 0) == 0) name = line.substr(7);
            if (line.rfind("data: ", 0) == 0) data = line.substr(6);
          }
          buf_.erase(0, cut + 2);
          if (!name.empty()) events_.emplace_back(name, json::parse(data, nullptr, false));
        }
        return !stop_.load();
      });
    });
  }
  ~EventLog() {
    stop_ = true;  // the server's heartbeats (--heartbeat 0.2) wake the receiver
    thread_.join();
  }
  // Waits until an event satisfies `pred`.
  bool wait_for(const std::function<bool(const std::string&, const json&)>& pred, std::chrono::seconds t = 60s) {
    const auto end = std::chrono::steady_clock::now() + t;
    while (std::chrono::steady_clock::now() < end) {
      if (any(pred)) return true;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }
  bool any(const std::function<bool(const std::string&, const json&)>& pred) {
    std::lock_guard lock(m_);
    for (const auto& [n, d] : events_)
      if (pred(n, d)) return true;
    return false;
  }
  std::string dump() {
    std::lock_guard lock(m_);
    std::string out;
    for (const auto& [n, d] : events_) out += n + " " + d.dump() + "\n";
    return out;
  }

 private:
  httplib::Client client_;
  std::thread thread_;
  std::mutex m_;
  std::string buf_;
  std::vector<std::pair<std::string, json>> events_;
  std::atomic<bool> stop_{false};
};

bool is_state_of(const std::string& name, const json& d, const std::string& id, const std::string& state) {
  return name == "state" && d.is_object() && d.value("id", "") == id && d.value("state", "") == state;
}

TEST(server_web, OnlyTheOwnerSeesSnapshotsAndEvents) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const std::string ann = token_for("ann", data, dir.path()), bob = token_for("bob", data, dir.path());
  Server srv(data, {"--heartbeat", "0.2"});
  auto ca = srv.client(ann), cb = srv.client(bob);
  EventLog bob_hears(srv, bob);
  ASSERT_TRUE(bob_hears.wait_for([](const std::string& n, const json&) { return n == "ready"; }));
  const std::string id = submit(ca, radial_spec());
  ASSERT_EQ(wait_state(ca, id, {"succeeded", "failed"})["state"], "succeeded");
  expect_problem(cb.Get(("/runs/" + id + "/snapshots").c_str()), 404, "no run");
  expect_problem(cb.Get(("/runs/" + id + "/snapshots/final").c_str()), 404, "no run");
  expect_problem(cb.Get(("/runs/" + id + "/shapes").c_str()), 404, "no run");
  EXPECT_EQ(ca.Get(("/runs/" + id + "/snapshots/final").c_str())->status, 200);
  // A radial run without snapshot_every still has its final state.
  EXPECT_EQ(get_json(ca, "/runs/" + id + "/snapshots")["snapshots"].size(), 1u);
  // bob's own run reaches him; ann's never did.
  const std::string mine = submit(cb, radial_spec());
  EXPECT_TRUE(bob_hears.wait_for([&](const std::string& n, const json& d) { return is_state_of(n, d, mine, "succeeded"); }))
      << bob_hears.dump();
  EXPECT_FALSE(bob_hears.any([&](const std::string&, const json& d) { return d.is_object() && d.value("id", "") == id; }))
      << bob_hears.dump();
}

TEST(server_web, EventsStreamTellsTheStatesAndProgressOfEveryRun) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--heartbeat", "0.2"});
  auto c = srv.client();
  EventLog log(srv, "");
  ASSERT_TRUE(log.wait_for([](const std::string& n, const json&) { return n == "ready"; }));
  const std::string id = submit(c, long_radial_spec());
  for (const char* st : {"queued", "running", "succeeded"})
    EXPECT_TRUE(log.wait_for([&](const std::string& n, const json& d) { return is_state_of(n, d, id, st); }, 180s))
        << st << "\n" << log.dump();
  EXPECT_TRUE(log.any([&](const std::string& n, const json& d) {
    return n == "progress" && d.value("id", "") == id && d.contains("fraction");
  })) << log.dump();
}

TEST(server_web, OpenApiNamesTheWebRoutes) {
  // The whole document is validated by server_api.OpenApiDocumentValidates.
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const json doc = get_json(c, "/openapi.json");
  for (const char* p : {"/", "/static/{path}", "/events", "/runs/{id}/snapshots", "/runs/{id}/snapshots/{n}",
                        "/runs/{id}/shapes"})
    EXPECT_TRUE(doc["paths"].contains(p)) << p;
  for (const char* s : {"SnapshotList", "Snapshot", "Shapes"}) EXPECT_TRUE(doc["components"]["schemas"].contains(s)) << s;
}
