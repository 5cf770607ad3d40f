#include "app.hpp"

#include <httplib.h>
#include <netdb.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>

#include "auth.hpp"
#include "backup.hpp"
#include "config.hpp"
#include "data_lock.hpp"
#include "executor.hpp"
#include "guarded_server.hpp"
#include "http_api.hpp"
#include "metrics.hpp"
#include "retention.hpp"
#include "sample_watcher.hpp"
#include "sse.hpp"
#include "store.hpp"

namespace tube::server {

namespace fs = std::filesystem;

namespace {

int usage(const std::string& why) {
  std::cerr << "dem-server: " << why << "\n" << server_usage();
  return 2;
}

fs::path db_path(const std::string& data) { return fs::path(data) / "server.db"; }

// Why host:port cannot be bound, from a bind of our own (httplib says only that it
// failed): "the port is in use", "not an address of this machine", ...
std::string bind_failure(const std::string& host, int port) {
  addrinfo hints{}, *found = nullptr;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  if (::getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &found) != 0 || !found)
    return "'" + host + "' is not a host name or address this machine can resolve";
  std::string why = "bind failed";
  const int s = ::socket(found->ai_family, found->ai_socktype, found->ai_protocol);
  const int yes = 1;
  if (s >= 0) ::setsockopt(s, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  if (s >= 0 && ::bind(s, found->ai_addr, found->ai_addrlen) != 0) {
    if (errno == EADDRINUSE)
      why = "the port is in use (by another dem-server, or another program: `ss -ltnp 'sport = :" +
            std::to_string(port) + "'` names it); give another --port";
    else if (errno == EADDRNOTAVAIL)
      why = host + " is not an address of this machine";
    else if (errno == EACCES)
      why = "permission denied (ports below 1024 need privileges)";
    else
      why = std::strerror(errno);
  }
  if (s >= 0) ::close(s);
  ::freeaddrinfo(found);
  return why;
}

// `dem version` of the engine binary: "0.1.0 (git b54d132)".
EngineInfo engine_info(const std::string& path) {
  EngineInfo e;
  e.path = path;
  std::string cmd = "'";
  for (char ch : path) cmd += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  cmd += "' version 2>/dev/null";
  if (FILE* p = ::popen(cmd.c_str(), "r")) {
    char buf[256];
    while (std::fgets(buf, sizeof buf, p)) e.version += buf;
    ::pclose(p);
  }
  while (!e.version.empty() && (e.version.back() == '\n' || e.version.back() == ' ')) e.version.pop_back();
  const auto g = e.version.find("(git ");
  if (g != std::string::npos) {
    const auto end = e.version.find(')', g);
    e.git_revision = e.version.substr(g + 5, end == std::string::npos ? std::string::npos : end - g - 5);
  }
  return e;
}

int token_command(const std::vector<std::string>& args) {
  // token add NAME [--admin] --data DIR | token list --data DIR | token remove NAME --data DIR
  std::string sub = args.size() > 1 ? args[1] : "";
  std::string name, data;
  bool admin = false;
  for (std::size_t k = 2; k < args.size(); ++k) {
    if (args[k] == "--admin") admin = true;
    else if (args[k] == "--data" && k + 1 < args.size()) data = args[++k];
    else if (name.empty() && args[k][0] != '-') name = args[k];
    else return usage("unexpected argument '" + args[k] + "' for 'token " + sub + "'");
  }
  if (data.empty()) return usage("token commands need --data DIR (the server's data folder)");
  if ((sub == "add" || sub == "remove") && name.empty()) return usage("token " + sub + " needs a NAME");
  if (sub != "add" && sub != "list" && sub != "remove") return usage("token needs add, list or remove");
  try {
    fs::create_directories(data);
    Store store(db_path(data).string());
    if (sub == "add") {
      std::cout << Auth::add_token(store, name, admin) << "\n";
      std::cerr << "dem-server: token for '" << name << "'" << (admin ? " (admin)" : "")
                << " added; it is shown only now (the server keeps its SHA-256)\n";
    } else if (sub == "list") {
      for (const auto& t : store.list_tokens())
        std::cout << t.name << (t.admin ? " admin " : " user ") << t.created_at << "\n";
    } else if (!store.remove_token(name)) {
      std::cerr << "dem-server: no token named '" << name << "'\n";
      return 1;
    }
  } catch (const std::exception& e) {
    std::cerr << "dem-server: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int serve(const ServerConfig& cfg) {
  // SIGTERM / SIGINT are taken by one thread with sigwait (blocked everywhere else,
  // including the threads made below, which inherit the mask).
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  std::string engine = cfg.engine;
  if (engine.empty()) {
    std::error_code ec;
    engine = (fs::read_symlink("/proc/self/exe", ec).parent_path() / "dem").string();
  }
  if (::access(engine.c_str(), X_OK) != 0) {
    std::cerr << "dem-server: the engine binary " << engine
              << " is missing or not executable (build it, or give --engine PATH)\n";
    return 2;
  }
  engine = fs::absolute(engine).string();
  try {
    fs::create_directories(fs::path(cfg.data_dir) / "runs");
  } catch (const std::exception& e) {
    std::cerr << "dem-server: cannot use the data folder " << cfg.data_dir << ": " << e.what() << "\n";
    return 1;
  }
  ServerConfig c = cfg;
  c.data_dir = fs::absolute(cfg.data_dir).string();
  // Before anything reads the folder: a second server must not recover (kill) the
  // first one's engines.
  std::unique_ptr<DataLock> lock;
  try {
    lock = std::make_unique<DataLock>(c.data_dir, "serve");
  } catch (const std::exception& e) {
    std::cerr << "dem-server: " << e.what() << "\n";
    return 1;
  }
  if (!c.run_dir.empty()) {
    try {
      fs::create_directories(c.run_dir);
      c.run_dir = fs::absolute(c.run_dir).string();
    } catch (const std::exception& e) {
      std::cerr << "dem-server: cannot use the run folder " << c.run_dir << ": " << e.what() << "\n";
      return 1;
    }
  }

  std::unique_ptr<Store> store;
  try {
    store = std::make_unique<Store>(db_path(c.data_dir).string());
  } catch (const std::exception& e) {
    std::cerr << "dem-server: " << e.what() << "\n";
    return 1;
  }
  if (store->token_count() == 0 && !is_loopback_host(c.host)) {
    std::cerr << "dem-server: refusing to listen on " << c.host
              << " without API tokens: anyone on the network could run jobs. Add one with\n"
                 "  dem-server token add NAME --data "
              << c.data_dir << "\nor listen on 127.0.0.1.\n";
    return 2;
  }
  if (!is_loopback_host(c.host) && c.tls_cert.empty() && !c.insecure_http) {
    std::cerr << "dem-server: refusing to listen on " << c.host
              << " without TLS: API tokens would cross the network in clear. Give --tls-cert FILE --tls-key FILE\n"
                 "(README, \"A shared lab server\", says how to make them), or --insecure-http when something\n"
                 "else encrypts the traffic (a TLS proxy on this machine, a private network you trust).\n";
    return 2;
  }
  const EngineInfo info = engine_info(engine);
  if (info.version.empty()) {
    std::cerr << "dem-server: " << engine << " version gave no answer: is it the tube-dem engine?\n";
    return 2;
  }

  ConnectionLimits limits;
  limits.head_timeout = c.header_timeout;
  limits.max_head_bytes = c.max_header_bytes;
  limits.body_timeout = c.body_timeout;
  GuardedServer svr(limits);
  if (!c.tls_cert.empty()) {
    try {
      svr.use_tls(c.tls_cert, c.tls_key);
    } catch (const std::exception& e) {
      std::cerr << "dem-server: " << e.what() << "\n";
      return 2;
    }
  }
  // httplib's default sets SO_REUSEPORT, with which a second server binds the same
  // port and the kernel splits the connections between the two. SO_REUSEADDR alone
  // only lets a restart bind over connections still in TIME_WAIT.
  svr.set_socket_options([](int sock) {
    const int yes = 1;
    ::setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  // Bound before the recovery, so that a port in use fails the start before it
  // touches a run. --port 0: the kernel picks a free port (tests); the log names it.
  const int port = c.port == 0 ? svr.bind_to_any_port(c.host) : (svr.bind_to_port(c.host, c.port) ? c.port : -1);
  if (port <= 0) {
    std::cerr << "dem-server: cannot listen on " << c.host << ":" << c.port << ": " << bind_failure(c.host, c.port)
              << "\n";
    return 1;
  }
  c.port = port;
  EventHub hub;
  Metrics metrics;
  std::unique_ptr<Executor> executor;
  try {
    executor = std::make_unique<Executor>(*store, hub, c, engine);
  } catch (const std::exception& e) {
    std::cerr << "dem-server: " << e.what() << "\n";
    return 2;
  }
  Executor& exec = *executor;
  try {
    exec.recover();
  } catch (const std::exception& e) {
    std::cerr << "dem-server: recovering interrupted runs failed: " << e.what() << "\n";
    return 1;
  }
  // Chained runs whose sample run failed while the server was down fail now.
  SampleWatcher watcher(*store, hub);
  try {
    watcher.sweep();
  } catch (const std::exception& e) {
    std::cerr << "dem-server: failing the runs of failed samples: " << e.what() << "\n";
    return 1;
  }
  HttpApi api(*store, exec, hub, metrics, c, info);
  api.install(svr);
  exec.start();
  watcher.start();
  std::atomic<bool> signalled{false};
  std::thread signals([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    signalled = true;
    std::cerr << "dem-server: " << (sig == SIGTERM ? "SIGTERM" : "SIGINT")
              << (c.launcher == "slurm" ? ": stopping (Slurm jobs go on; the next start re-attaches to them)\n"
                                        : ": stopping (running runs are checkpointed and resume at the next start)\n");
    hub.shutdown();
    svr.stop();
  });
  // One write of the whole line: a test or script that polls the log for the
  // port must never read "...127.0.0.1:" without it (std::cerr writes each
  // << at once, so a line built piece by piece can be read half written).
  std::ostringstream ready;
  ready << "dem-server: listening on " << (svr.tls() ? "https" : "http") << "://" << c.host << ":" << c.port
        << " (data " << c.data_dir << ", engine " << info.version << ", "
        << (c.launcher == "slurm" ? std::string("launcher slurm") : std::to_string(c.workers) + " worker(s)") << ", "
        << (store->token_count() ? "tokens required" : "no tokens: owner 'local'") << ")\n";
  std::cerr << ready.str() << std::flush;
  svr.listen_after_bind();
  hub.shutdown();
  exec.stop();
  watcher.stop();
  // The signal thread is still in sigwait when listen ended for another reason.
  if (!signalled) pthread_kill(signals.native_handle(), SIGTERM);
  signals.join();
  std::cerr << "dem-server: stopped\n";
  return 0;
}

}  // namespace

int server_main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h" || args[0] == "help")) {
    std::cout << server_usage();
    return 0;
  }
  if (!args.empty() && (args[0] == "version" || args[0] == "--version")) {
    std::cout << TUBE_SERVER_VERSION << "\n";
    return 0;
  }
  if (!args.empty() && args[0] == "token") return token_command(args);
  if (!args.empty() && args[0] == "prune") return prune_command({args.begin() + 1, args.end()});
  if (!args.empty() && args[0] == "backup") return backup_command({args.begin() + 1, args.end()});
  if (!args.empty() && args[0] == "restore") return restore_command({args.begin() + 1, args.end()});
  ServerConfig cfg;
  try {
    cfg = parse_server_args(args);
  } catch (const std::invalid_argument& e) {
    return usage(e.what());
  }
  return serve(cfg);
}

}  // namespace tube::server
