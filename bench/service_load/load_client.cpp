// A bounded load on a running dem-server (loopback only): while the given runs write
// their histories, clients poll what the web page and scripts poll, and the latency
// of every request is kept per route.
//
//   service_load --port P --runs ID1,ID2 [--seconds 90] [--history-clients 20]
//                [--list-clients 20] [--sse-clients 10]
//
// - history clients: GET /runs/{id}/history?columns=step,kinetic_energy (a plot's
//   columns), the runs in turn, a 1 s pause between requests;
// - list clients: GET /runs?limit=20, a 0.25 s pause;
// - SSE clients: GET /runs/{id}/events, the latency being the time to the first
//   event; each stream is read for 2 s, then closed, then opened again.
// It stops when every run has finished or after --seconds, and prints one line per
// route: `route=... n=... p50_ms=... p90_ms=... p99_ms=... max_ms=... errors=...`,
// then `run=ID rows=N started=... finished=...` per run.
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

struct Samples {
  std::mutex m;
  std::map<std::string, std::vector<double>> ms;
  std::map<std::string, int> errors;
  void add(const std::string& route, double v) {
    std::lock_guard lock(m);
    ms[route].push_back(v);
  }
  void error(const std::string& route) {
    std::lock_guard lock(m);
    ++errors[route];
  }
};

double since_ms(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const auto k = static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size()) - 1, p * static_cast<double>(v.size())));
  return v[k];
}

// Sleeps `s` seconds unless stopped meanwhile.
void pause(const std::atomic<bool>& stop, double s) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  while (!stop && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(20));
}

std::string field(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return "";
  auto v = at + key.size() + 3;
  if (v < json.size() && json[v] == '"') {
    const auto end = json.find('"', v + 1);
    return json.substr(v + 1, end - v - 1);
  }
  const auto end = json.find_first_of(",}", v);
  return json.substr(v, end - v);
}

}  // namespace

int main(int argc, char** argv) {
  int port = 0, history_clients = 20, list_clients = 20, sse_clients = 10;
  double seconds = 90;
  std::vector<std::string> runs;
  for (int k = 1; k + 1 < argc; k += 2) {
    const std::string a = argv[k], v = argv[k + 1];
    if (a == "--port") port = std::atoi(v.c_str());
    else if (a == "--seconds") seconds = std::atof(v.c_str());
    else if (a == "--history-clients") history_clients = std::atoi(v.c_str());
    else if (a == "--list-clients") list_clients = std::atoi(v.c_str());
    else if (a == "--sse-clients") sse_clients = std::atoi(v.c_str());
    else if (a == "--runs") {
      std::istringstream in(v);
      for (std::string id; std::getline(in, id, ',');) runs.push_back(id);
    } else {
      std::cerr << "service_load: unknown option " << a << "\n";
      return 2;
    }
  }
  if (port <= 0 || runs.empty() || seconds <= 0 || seconds > 3600) {
    std::cerr << "usage: service_load --port P --runs ID1,ID2 [--seconds 90 (at most 3600)] [--history-clients 20] "
                 "[--list-clients 20] [--sse-clients 10]\n";
    return 2;
  }
  Samples samples;
  std::atomic<bool> stop{false};
  std::vector<std::thread> clients;
  auto client = [&] {
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(120, 0);
    c.set_keep_alive(true);
    return c;
  };
  for (int k = 0; k < history_clients; ++k)
    clients.emplace_back([&, k] {
      auto c = client();
      for (std::size_t n = static_cast<std::size_t>(k); !stop; ++n) {
        const std::string path = "/runs/" + runs[n % runs.size()] + "/history?columns=step,kinetic_energy";
        const auto t0 = Clock::now();
        auto r = c.Get(path.c_str());
        if (r && r->status == 200) samples.add("history", since_ms(t0));
        else samples.error("history");
        pause(stop, 1.0);
      }
    });
  for (int k = 0; k < list_clients; ++k)
    clients.emplace_back([&] {
      auto c = client();
      while (!stop) {
        const auto t0 = Clock::now();
        auto r = c.Get("/runs?limit=20");
        if (r && r->status == 200) samples.add("list", since_ms(t0));
        else samples.error("list");
        pause(stop, 0.25);
      }
    });
  for (int k = 0; k < sse_clients; ++k)
    clients.emplace_back([&, k] {
      for (std::size_t n = static_cast<std::size_t>(k); !stop; ++n) {
        httplib::Client c("127.0.0.1", port);
        c.set_read_timeout(10, 0);
        const auto t0 = Clock::now();
        bool first = false;
        auto r = c.Get(("/runs/" + runs[n % runs.size()] + "/events").c_str(), [&](const char* d, size_t len) {
          if (!first && std::string(d, len).find("event:") != std::string::npos) {
            first = true;
            samples.add("events", since_ms(t0));
          }
          return !stop && since_ms(t0) < 2000;
        });
        if (!first) samples.error("events");
        pause(stop, 0.5);
      }
    });
  // Until every run has finished, or the time is up.
  const auto start = Clock::now();
  auto monitor = client();
  std::map<std::string, std::string> last;
  while (since_ms(start) < seconds * 1000) {
    bool all_done = true;
    for (const auto& id : runs) {
      auto r = monitor.Get(("/runs/" + id).c_str());
      if (r && r->status == 200) last[id] = r->body;
      const std::string state = field(last[id], "state");
      if (state != "succeeded" && state != "failed" && state != "canceled") all_done = false;
    }
    if (all_done) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  stop = true;
  for (auto& t : clients) t.join();
  for (const char* route : {"history", "list", "events"}) {
    const auto& v = samples.ms[route];
    std::printf("route=%s n=%zu p50_ms=%.1f p90_ms=%.1f p99_ms=%.1f max_ms=%.1f errors=%d\n", route, v.size(),
                percentile(v, 0.5), percentile(v, 0.9), percentile(v, 0.99), v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()),
                samples.errors[route]);
  }
  for (const auto& id : runs) {
    auto h = monitor.Get(("/runs/" + id + "/history?columns=step").c_str());
    const std::size_t rows = h && h->status == 200 ? static_cast<std::size_t>(std::count(h->body.begin(), h->body.end(), ']')) - 2 : 0;
    std::printf("run=%s state=%s rows=%zu started=%s finished=%s\n", id.c_str(), field(last[id], "state").c_str(), rows,
                field(last[id], "started_at").c_str(), field(last[id], "finished_at").c_str());
  }
  std::printf("elapsed_s=%.1f\n", since_ms(start) / 1000);
  return 0;
}
