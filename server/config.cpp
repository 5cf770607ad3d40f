#include "config.hpp"

#include <cctype>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace tube::server {

namespace {

long parse_int(const std::string& name, const std::string& v, long lo, long hi) {
  std::size_t used = 0;
  long x = 0;
  try {
    x = std::stol(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || v.empty() || x < lo || x > hi)
    throw std::invalid_argument(name + " must be a whole number from " + std::to_string(lo) + " to " +
                                std::to_string(hi) + " (got '" + v + "')");
  return x;
}

double parse_seconds(const std::string& name, const std::string& v, double lo) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || v.empty() || !std::isfinite(x) || x < lo)
    throw std::invalid_argument(name + " must be a number of seconds >= " + std::to_string(lo) + " (got '" + v + "')");
  return x;
}

}  // namespace

std::uint64_t parse_bytes(const std::string& name, const std::string& v) {
  std::size_t used = 0;
  double x = -1;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  double unit = 1;
  if (used + 1 == v.size()) {
    const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(v.back())));
    unit = u == 'K' ? 1024.0 : u == 'M' ? 1048576.0 : u == 'G' ? 1073741824.0 : u == 'T' ? 1099511627776.0 : 0;
    if (unit > 0) ++used;
  }
  if (v.empty() || used != v.size() || !std::isfinite(x) || x < 0 || x * unit > 9e18)
    throw std::invalid_argument(name + " must be a size in bytes, optionally with K, M, G or T (got '" + v + "')");
  return static_cast<std::uint64_t>(x * unit);
}

const char* server_usage() {
  return "usage:\n"
         "  dem-server [serve] [--host 127.0.0.1] [--port 8080] [--data DIR (data/server)]\n"
         "             [--workers N (1)] [--max-threads N (nproc)] [--engine PATH (dem beside dem-server)]\n"
         "             [--max-body BYTES (1048576)] [--max-shells N (5000)] [--max-bodies N (20000)]\n"
         "             [--max-queued-per-user N (20)] [--checkpoint-every S (60)] [--cancel-grace S (5)]\n"
         "             [--max-sse N (64)] [--http-threads N (max-sse + 32)] [--heartbeat S (15)]\n"
         "             [--max-attempts N (3)] [--web-root DIR (../share/tube-dem/web beside dem-server)]\n"
         "             [--tls-cert FILE --tls-key FILE (PEM: HTTPS)] [--insecure-http]\n"
         "             [--header-timeout S (10)] [--max-header-bytes N (32768)] [--body-timeout S (120)]\n"
         "             [--auth-failures N (10 a minute per client address; 0 = no limit)]\n"
         "             [--max-disk-per-user BYTES (none; e.g. 50G)]\n"
         "  dem-server token add NAME [--admin] --data DIR     prints a new API token\n"
         "  dem-server token list --data DIR\n"
         "  dem-server token remove NAME --data DIR\n"
         "  dem-server prune --data DIR --older-than DAYS [--dry-run]\n"
         "                                   deletes finished runs older than DAYS (the server stopped)\n"
         "  dem-server backup --data DIR OUT  a consistent copy of DIR (database and run files) into\n"
         "                                   the new folder OUT, while the server runs\n"
         "  dem-server restore BACKUP --data DIR   a backup into the new (or empty) data folder DIR\n"
         "  dem-server version\n"
         "Without any token the server listens on loopback only and every run belongs to 'local'.\n"
         "Another --host needs tokens and --tls-cert/--tls-key (or --insecure-http).\n";
}

ServerConfig parse_server_args(const std::vector<std::string>& args) {
  ServerConfig c;
  for (std::size_t k = 0; k < args.size(); ++k) {
    const std::string& a = args[k];
    if (k == 0 && a == "serve") continue;
    auto value = [&]() -> const std::string& {
      if (k + 1 >= args.size()) throw std::invalid_argument(a + " needs a value");
      return args[++k];
    };
    if (a == "--host") c.host = value();
    else if (a == "--port") c.port = static_cast<int>(parse_int(a, value(), 0, 65535));
    else if (a == "--data") c.data_dir = value();
    else if (a == "--engine") c.engine = value();
    else if (a == "--web-root") c.web_root = value();
    else if (a == "--workers") c.workers = static_cast<int>(parse_int(a, value(), 1, 256));
    else if (a == "--max-threads") c.max_threads = static_cast<int>(parse_int(a, value(), 1, 256));
    else if (a == "--max-body") c.max_body_bytes = static_cast<std::size_t>(parse_int(a, value(), 1024, 1L << 30));
    else if (a == "--max-shells") c.max_shells = static_cast<int>(parse_int(a, value(), 1, 100000000));
    else if (a == "--max-bodies") c.max_bodies = static_cast<int>(parse_int(a, value(), 1, 100000000));
    else if (a == "--max-queued-per-user") c.max_queued_per_user = static_cast<int>(parse_int(a, value(), 1, 1000000));
    else if (a == "--checkpoint-every") c.checkpoint_every = parse_seconds(a, value(), 0);
    else if (a == "--cancel-grace") c.cancel_grace = parse_seconds(a, value(), 0);
    else if (a == "--max-sse") c.max_sse = static_cast<int>(parse_int(a, value(), 1, 10000));
    else if (a == "--http-threads") c.http_threads = static_cast<int>(parse_int(a, value(), 2, 20000));
    else if (a == "--heartbeat") c.heartbeat = parse_seconds(a, value(), 0.05);
    else if (a == "--max-attempts") c.max_attempts = static_cast<int>(parse_int(a, value(), 1, 100));
    else if (a == "--tls-cert") c.tls_cert = value();
    else if (a == "--tls-key") c.tls_key = value();
    else if (a == "--insecure-http") c.insecure_http = true;
    else if (a == "--header-timeout") c.header_timeout = parse_seconds(a, value(), 0.1);
    else if (a == "--max-header-bytes") c.max_header_bytes = static_cast<std::size_t>(parse_int(a, value(), 1024, 1L << 24));
    else if (a == "--body-timeout") c.body_timeout = parse_seconds(a, value(), 0.1);
    else if (a == "--auth-failures") c.auth_failures = static_cast<int>(parse_int(a, value(), 0, 1000000));
    else if (a == "--max-disk-per-user") c.max_disk_per_user = parse_bytes(a, value());
    else throw std::invalid_argument("unknown option '" + a + "'");
  }
  if (c.max_threads == 0) c.max_threads = std::max(1u, std::thread::hardware_concurrency());
  if (c.http_threads == 0) c.http_threads = c.max_sse + 32;
  if (c.tls_cert.empty() != c.tls_key.empty())
    throw std::invalid_argument("--tls-cert and --tls-key go together (the certificate and its private key)");
  if (c.http_threads <= c.max_sse)
    throw std::invalid_argument("--http-threads must exceed --max-sse, or SSE listeners could take every thread");
  return c;
}

bool is_loopback_host(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

}  // namespace tube::server
