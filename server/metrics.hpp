// Prometheus text exposition (format 0.0.4) at /metrics: runs per state, queue
// depth, runs executing, runs per launcher and state, SSE listeners, HTTP requests
// by status code.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace tube::server {

struct Gauges {
  std::map<std::string, std::int64_t> runs_by_state;
  int executing = 0;
  int sse_listeners = 0;
  std::map<std::pair<std::string, std::string>, std::int64_t> runs_by_launcher_state;  // (launcher, state)
};

class Metrics {
 public:
  void count_request(int status);
  std::string render(const Gauges& g);

 private:
  std::mutex m_;
  std::map<int, std::uint64_t> by_status_;
};

}  // namespace tube::server
