// Live run events for Server-Sent Events listeners (GET /runs/{id}/events).
//
// The executor publishes each run's progress, state changes and engine events here;
// a listener waits on one condition variable with a timeout (so it can send
// heartbeats and notice a closed connection) and takes every message newer than its
// cursor. Only the last kKeep messages of a run are kept: a slow listener skips old
// progress, never blocks the executor. Listeners are counted so that the HTTP layer
// can bound them (503 past --max-sse) and never let them take every server thread.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace tube::server {

struct HubMessage {
  std::uint64_t seq = 0;
  std::string event;  // SSE event name: "state", "progress", "engine_event"
  std::string data;   // JSON text
  bool final = false; // the run reached a final state
};

class EventHub {
 public:
  static constexpr std::size_t kKeep = 64;

  void publish(const std::string& run_id, const std::string& event, const std::string& data, bool final = false);
  // The sequence number of the newest message of any run (a listener's first cursor).
  std::uint64_t current_seq();
  // The run's messages with seq > after; waits up to `timeout` when there is none.
  std::vector<HubMessage> wait(const std::string& run_id, std::uint64_t after, std::chrono::milliseconds timeout);
  // Every run's messages with seq > cursor, each with its run id, oldest first; waits
  // up to `timeout` when there is none (GET /events, the web page's run list). The
  // cursor moves to the newest seq (also past messages already pruned).
  std::vector<std::pair<std::string, HubMessage>> wait_any(std::uint64_t& cursor, std::chrono::milliseconds timeout);
  // Wakes every listener (server stopping).
  void shutdown();
  bool stopping();

  // Listener slots: acquire() is false when `max` are taken.
  bool acquire(int max);
  void release();
  int listeners();

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::uint64_t seq_ = 0;
  bool stopping_ = false;
  int listeners_ = 0;
  std::map<std::string, std::deque<HubMessage>> runs_;
  std::deque<std::pair<std::chrono::steady_clock::time_point, std::string>> finished_;  // pruned later
};

}  // namespace tube::server
