#include "metrics.hpp"

#include <sstream>

namespace tube::server {

void Metrics::count_request(int status) {
  std::lock_guard lock(m_);
  ++by_status_[status];
}

std::string Metrics::render(const Gauges& g) {
  std::ostringstream o;
  o << "# HELP tube_runs Runs in the store by state.\n# TYPE tube_runs gauge\n";
  for (const auto& [state, n] : g.runs_by_state) o << "tube_runs{state=\"" << state << "\"} " << n << "\n";
  const auto q = g.runs_by_state.find("queued");
  o << "# HELP tube_queue_depth Runs waiting for a worker.\n# TYPE tube_queue_depth gauge\n"
    << "tube_queue_depth " << (q == g.runs_by_state.end() ? 0 : q->second) << "\n";
  o << "# HELP tube_runs_executing Runs executing now (engine child processes, Slurm jobs that have started).\n# TYPE tube_runs_executing gauge\n"
    << "tube_runs_executing " << g.executing << "\n";
  o << "# HELP tube_runs_by_launcher Runs in the store by launcher (what started their last attempt, or will start "
       "them) and state.\n# TYPE tube_runs_by_launcher gauge\n";
  for (const auto& [key, n] : g.runs_by_launcher_state)
    o << "tube_runs_by_launcher{launcher=\"" << key.first << "\",state=\"" << key.second << "\"} " << n << "\n";
  o << "# HELP tube_sse_listeners Open /runs/{id}/events streams.\n# TYPE tube_sse_listeners gauge\n"
    << "tube_sse_listeners " << g.sse_listeners << "\n";
  o << "# HELP tube_http_requests_total HTTP requests answered, by status code.\n"
    << "# TYPE tube_http_requests_total counter\n";
  std::lock_guard lock(m_);
  for (const auto& [code, n] : by_status_) o << "tube_http_requests_total{code=\"" << code << "\"} " << n << "\n";
  return o.str();
}

}  // namespace tube::server
