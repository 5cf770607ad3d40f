#include "auth_throttle.hpp"

#include <iostream>

namespace tube::server {

int AuthThrottle::blocked_for(const std::string& address) {
  if (limit_ <= 0) return 0;
  std::lock_guard lock(m_);
  const auto it = entries_.find(address);
  if (it == entries_.end() || it->second.count < limit_) return 0;
  const auto left = it->second.first + kWindow - Clock::now();
  if (left <= Clock::duration::zero()) {
    entries_.erase(it);
    return 0;
  }
  return static_cast<int>(std::chrono::ceil<std::chrono::seconds>(left).count());
}

void AuthThrottle::failed(const std::string& address, const std::string& why) {
  if (limit_ <= 0) return;
  std::lock_guard lock(m_);
  const auto now = Clock::now();
  // Bounded: past 10000 addresses, the ones whose minute is over go.
  if (entries_.size() > 10000)
    for (auto it = entries_.begin(); it != entries_.end();)
      it = now - it->second.first > kWindow ? entries_.erase(it) : std::next(it);
  Entry& e = entries_[address];
  if (e.count == 0 || now - e.first > kWindow) e = Entry{now, 0};
  ++e.count;
  std::cerr << "dem-server: failed authentication from " << address << " (" << why << "; " << e.count << " in "
            << std::chrono::duration_cast<std::chrono::seconds>(now - e.first).count() << " s)\n";
  if (e.count == limit_)
    std::cerr << "dem-server: " << limit_ << " failed authentications from " << address
              << " within a minute (--auth-failures): its requests get 429 until the minute is over\n";
}

}  // namespace tube::server
