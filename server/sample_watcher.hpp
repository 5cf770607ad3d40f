// The watcher of chained runs (issue 18): a campaign's second-stage member waits in the
// queue while its sample run has not succeeded (Store::claim_next_queued), and is failed
// when the sample run fails or is canceled. Chaining is a property of the queue, so a
// server restart changes nothing about it.
#pragma once

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "sse.hpp"
#include "store.hpp"

namespace tube::server {

// Fails queued runs whose sample run failed or was canceled (their state published to
// the hub), once at start and whenever a run reaches a final state; a sweep every few
// seconds is the safety net for a message missed.
class SampleWatcher {
 public:
  SampleWatcher(Store& store, EventHub& hub) : store_(store), hub_(hub) {}
  SampleWatcher(const SampleWatcher&) = delete;
  SampleWatcher& operator=(const SampleWatcher&) = delete;
  ~SampleWatcher() { stop(); }
  // One sweep now; returns the runs it failed.
  std::vector<std::string> sweep();
  void start();
  void stop();

 private:
  Store& store_;
  EventHub& hub_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

}  // namespace tube::server
