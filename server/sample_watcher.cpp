#include "sample_watcher.hpp"

#include <chrono>
#include <iostream>

#include <nlohmann/json.hpp>

#include "ids.hpp"

namespace tube::server {

using nlohmann::json;

std::vector<std::string> SampleWatcher::sweep() {
  const auto ids = store_.fail_runs_without_sample(now_rfc3339());
  for (const std::string& id : ids) hub_.publish(id, "state", json({{"id", id}, {"state", "failed"}}).dump(), true);
  return ids;
}

void SampleWatcher::start() {
  stopping_ = false;
  thread_ = std::thread([this] {
    std::uint64_t cursor = hub_.current_seq();
    auto last = std::chrono::steady_clock::now();
    while (!stopping_ && !hub_.stopping()) {
      bool ended = false;
      for (const auto& [id, m] : hub_.wait_any(cursor, std::chrono::milliseconds(1000))) ended = ended || m.final;
      if (!ended && std::chrono::steady_clock::now() - last < std::chrono::seconds(5)) continue;
      last = std::chrono::steady_clock::now();
      try {
        sweep();
      } catch (const std::exception& e) {
        std::cerr << "dem-server: failing the runs of failed samples: " << e.what() << "\n";
      }
    }
  });
}

void SampleWatcher::stop() {
  stopping_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace tube::server
