// Failed authentications per client address (a shared server's tokens must not be
// guessable by trying): after `limit` requests with a wrong token from one address
// within a minute, that address gets 429 (with Retry-After) on every request that
// needs a token until the minute since its first failure is over. Requests without
// any token do not count (the web page's first request has none). Each failure and
// each block is logged on stderr.
//
// One address is one client only without a reverse proxy in front; behind one, all
// clients share the proxy's address (put the limit in the proxy then, or 0 here).
#pragma once

#include <chrono>
#include <map>
#include <mutex>
#include <string>

namespace tube::server {

class AuthThrottle {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::chrono::seconds kWindow{60};

  explicit AuthThrottle(int limit) : limit_(limit) {}
  // Seconds the address must still wait (> 0: answer 429), or 0.
  int blocked_for(const std::string& address);
  // A request from `address` presented a token that is not valid (`why`).
  void failed(const std::string& address, const std::string& why);

 private:
  struct Entry {
    Clock::time_point first;
    int count = 0;
  };
  int limit_;
  std::mutex m_;
  std::map<std::string, Entry> entries_;
};

}  // namespace tube::server
