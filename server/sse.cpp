#include "sse.hpp"

#include <algorithm>

namespace tube::server {

void EventHub::publish(const std::string& run_id, const std::string& event, const std::string& data, bool final) {
  {
    std::lock_guard lock(m_);
    auto& q = runs_[run_id];
    q.push_back({++seq_, event, data, final});
    while (q.size() > kKeep) q.pop_front();
    const auto now = std::chrono::steady_clock::now();
    if (final) finished_.emplace_back(now, run_id);
    // A finished run's messages stay a minute for late listeners (they also read
    // the state from the store), then go: the map does not grow with the run count.
    while (!finished_.empty() && now - finished_.front().first > std::chrono::minutes(1)) {
      auto it = runs_.find(finished_.front().second);
      if (it != runs_.end() && !it->second.empty() && it->second.back().final) runs_.erase(it);
      finished_.pop_front();
    }
  }
  cv_.notify_all();
}

std::uint64_t EventHub::current_seq() {
  std::lock_guard lock(m_);
  return seq_;
}

std::vector<HubMessage> EventHub::wait(const std::string& run_id, std::uint64_t after,
                                       std::chrono::milliseconds timeout) {
  std::unique_lock lock(m_);
  auto newer = [&] {
    std::vector<HubMessage> out;
    auto it = runs_.find(run_id);
    if (it == runs_.end()) return out;
    for (const HubMessage& msg : it->second)
      if (msg.seq > after) out.push_back(msg);
    return out;
  };
  std::vector<HubMessage> out = newer();
  if (!out.empty() || stopping_) return out;
  cv_.wait_for(lock, timeout, [&] {
    out = newer();
    return !out.empty() || stopping_;
  });
  return out;
}

std::vector<std::pair<std::string, HubMessage>> EventHub::wait_any(std::uint64_t& cursor,
                                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(m_);
  std::vector<std::pair<std::string, HubMessage>> out;
  auto newer = [&] {
    if (seq_ <= cursor) return false;
    for (const auto& [id, q] : runs_)
      for (const HubMessage& msg : q)
        if (msg.seq > cursor) out.emplace_back(id, msg);
    std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second.seq < b.second.seq; });
    cursor = seq_;
    return true;
  };
  if (!newer() && !stopping_) cv_.wait_for(lock, timeout, [&] { return newer() || stopping_; });
  return out;
}

void EventHub::shutdown() {
  {
    std::lock_guard lock(m_);
    stopping_ = true;
  }
  cv_.notify_all();
}

bool EventHub::stopping() {
  std::lock_guard lock(m_);
  return stopping_;
}

bool EventHub::acquire(int max) {
  std::lock_guard lock(m_);
  if (listeners_ >= max) return false;
  ++listeners_;
  return true;
}

void EventHub::release() {
  std::lock_guard lock(m_);
  --listeners_;
}

int EventHub::listeners() {
  std::lock_guard lock(m_);
  return listeners_;
}

}  // namespace tube::server
