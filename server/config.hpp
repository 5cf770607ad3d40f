// dem-server's command line: every knob with its default, parsed in one place.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace tube::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string data_dir = "data/server";  // server.db and runs/<id>/
  std::string engine;                    // the `dem` binary; "" = beside dem-server
  std::string web_root;                  // the web page's files; "" = ../share/tube-dem/web beside dem-server
  int workers = 1;                       // runs executed at once
  int max_threads = 0;                   // OMP threads per run at most; 0 = nproc
  std::size_t max_body_bytes = 1 << 20;  // POST body limit (413)
  int max_shells = 5000;                 // deposition clusters / scene shells per spec (422)
  int max_bodies = 20000;                // scene bodies per spec (422)
  int max_queued_per_user = 20;          // queued + running runs per owner (429)
  double checkpoint_every = 60;          // s of wall time between child checkpoints
  double cancel_grace = 5;               // s between SIGTERM and SIGKILL
  int max_sse = 64;                      // concurrent /events listeners (503 past it)
  int http_threads = 0;                  // 0 = max_sse + 32
  double heartbeat = 15;                 // s between SSE comment heartbeats
  int max_attempts = 3;                  // child starts of one run before it is failed
  double batch_seconds = 0.5;            // NDJSON -> SQLite transaction cadence
  std::size_t batch_rows = 500;
  // Security of a shared server (README, "A shared lab server").
  std::string tls_cert, tls_key;         // PEM files: HTTPS; both or neither
  bool insecure_http = false;            // allow a non-loopback --host without TLS
  double header_timeout = 10;            // s for a request's head, from its first byte (408)
  std::size_t max_header_bytes = 32768;  // request line + headers (431)
  double body_timeout = 120;             // s for a request body, after its head (408)
  int auth_failures = 10;                // failed authentications per client address and minute before 429; 0 = no limit
  std::uint64_t max_disk_per_user = 0;   // bytes of run files per owner before new runs are refused (507); 0 = no quota
};

// Parses the options of `dem-server [serve]`. Throws std::invalid_argument with a
// message naming the bad option.
ServerConfig parse_server_args(const std::vector<std::string>& args);

// The usage text of dem-server.
const char* server_usage();

// "10G", "512M", "1.5T", "1000000" (bytes; K, M, G, T are powers of 1024) as bytes.
// Throws std::invalid_argument naming `name` on anything else.
std::uint64_t parse_bytes(const std::string& name, const std::string& v);

// True for 127.0.0.0/8, ::1 and "localhost".
bool is_loopback_host(const std::string& host);

}  // namespace tube::server
