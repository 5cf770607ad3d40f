// libFuzzer: raw bytes as one HTTP request to dem-server's API, in process: the
// request line, headers, query string and body go through cpp-httplib's own
// request parsing (Server::process_request on an in-memory stream, no socket) to
// HttpApi's router and handlers, on a real store in a temporary folder (one API
// token, "fuzz-token", so that both 401 and the handlers are reached). The
// executor is not started: submitted runs stay queued (and are cleared now and
// then). Event streams end at once (the hub is shut down), so they cannot hang.
#include <httplib.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>

#include "auth.hpp"
#include "config.hpp"
#include "executor.hpp"
#include "sha256.hpp"
#include "http_api.hpp"
#include "metrics.hpp"
#include "sse.hpp"
#include "store.hpp"

namespace {

using namespace tube::server;

class FuzzServer : public httplib::Server {
 public:
  bool feed(httplib::Stream& s) {
    bool closed = false;
    return process_request(s, true, closed, nullptr);
  }
};

// The request bytes to read; what is written back is kept (bounded).
class MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(std::string_view in) : in_(in) {}
  bool is_readable() const override { return true; }
  bool is_writable() const override { return out.size() < (16u << 20); }
  ssize_t read(char* ptr, std::size_t size) override {
    const std::size_t n = std::min(size, in_.size() - pos_);
    std::memcpy(ptr, in_.data() + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, std::size_t size) override {
    if (!is_writable()) return -1;
    out.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 40000;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 8080;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  std::string out;

 private:
  std::string_view in_;
  std::size_t pos_ = 0;
};

struct World {
  ServerConfig cfg;
  std::unique_ptr<Store> store;
  EventHub hub;
  Metrics metrics;
  std::unique_ptr<Executor> exec;
  std::unique_ptr<HttpApi> api;
  FuzzServer svr;
};
World* g = nullptr;
long g_inputs = 0;

void init() {
  g = new World;
  const char* base = std::getenv("TMPDIR");
  const std::filesystem::path dir =
      std::filesystem::path(base ? base : "/tmp") / ("tube-fuzz-http-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  g->cfg.data_dir = dir.string();
  g->cfg.max_body_bytes = 64 << 10;
  g->cfg.max_sse = 4;
  g->cfg.http_threads = 8;
  g->cfg.heartbeat = 0.01;
  g->store = std::make_unique<Store>((dir / "server.db").string());
  g->store->add_token("fuzz", sha256_hex("fuzz-token"), true, "2026-01-01T00:00:00Z");
  g->hub.shutdown();
  // The engine is never run; its check at submit is /bin/true (every spec passes it).
  g->exec = std::make_unique<Executor>(*g->store, g->hub, g->cfg, "/bin/true");
  g->api = std::make_unique<HttpApi>(*g->store, *g->exec, g->hub, g->metrics, g->cfg,
                                     EngineInfo{"/bin/true", "fuzz", ""});
  g->api->install(g->svr);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (!g) init();
  MemoryStream s(std::string_view(reinterpret_cast<const char*>(data), size));
  g->svr.feed(s);
  // A response, when there is one, is HTTP with a status line.
  if (!s.out.empty() && s.out.rfind("HTTP/1.1 ", 0) != 0) std::abort();
  // Keep the queue from filling up (429 for everything after 20 runs).
  if (++g_inputs % 64 == 0)
    for (const std::string& id : g->store->ids_in_state("queued")) {
      g->store->cancel_if_queued(id, "2026-01-01T00:00:00Z", "fuzz");
      g->store->delete_run(id);
    }
  return 0;
}
