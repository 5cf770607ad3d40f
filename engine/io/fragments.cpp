#include "io/fragments.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_set>

namespace tube {

namespace {

void check_bonds(std::size_t n, std::span<const std::int32_t> a, std::span<const std::int32_t> b,
                 std::span<const std::int8_t> intact, const char* who) {
  if (a.size() != b.size() || a.size() != intact.size()) {
    throw std::invalid_argument(std::string(who) + ": body_a, body_b and bond states have " +
                                std::to_string(a.size()) + ", " + std::to_string(b.size()) +
                                " and " + std::to_string(intact.size()) + " rows");
  }
  for (std::size_t k = 0; k < a.size(); ++k) {
    for (const std::int32_t body : {a[k], b[k]}) {
      if (body < 0 || static_cast<std::size_t>(body) >= n) {
        throw std::invalid_argument(std::string(who) + ": bond " + std::to_string(k) +
                                    " joins body " + std::to_string(body) + ", outside the " +
                                    std::to_string(n) + " bodies");
      }
    }
    if (intact[k] != 0 && intact[k] != 1) {
      throw std::invalid_argument(std::string(who) + ": bond " + std::to_string(k) + " has state " +
                                  std::to_string(intact[k]) + " (1 = intact, 0 = broken)");
    }
  }
}

}  // namespace

std::vector<std::int64_t> fragment_labels(std::size_t n, std::span<const std::int32_t> body_a,
                                          std::span<const std::int32_t> body_b,
                                          std::span<const std::int8_t> intact) {
  check_bonds(n, body_a, body_b, intact, "fragment_labels");
  // Union-find whose root is always the lowest body of its set (path halving).
  std::vector<std::size_t> parent(n);
  std::iota(parent.begin(), parent.end(), std::size_t{0});
  auto find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t k = 0; k < body_a.size(); ++k) {
    if (intact[k] == 0) continue;
    const std::size_t ra = find(static_cast<std::size_t>(body_a[k]));
    const std::size_t rb = find(static_cast<std::size_t>(body_b[k]));
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  // Roots are visited in ascending order, each first at its own (lowest) body.
  std::vector<std::int64_t> label(n, -1), out(n);
  std::int64_t next = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r = find(i);
    if (label[r] < 0) label[r] = next++;
    out[i] = label[r];
  }
  return out;
}

std::vector<std::int8_t> broken_flags(std::span<const std::int64_t> cluster,
                                      std::span<const std::int32_t> body_a,
                                      std::span<const std::int32_t> body_b,
                                      std::span<const std::int8_t> intact) {
  const std::size_t n = cluster.size();
  check_bonds(n, body_a, body_b, intact, "broken_flags");
  std::unordered_set<std::int64_t> broken_clusters;
  std::vector<std::int8_t> out(n, 0);
  for (std::size_t k = 0; k < body_a.size(); ++k) {
    if (intact[k] != 0) continue;
    for (const std::int32_t body : {body_a[k], body_b[k]}) {
      const std::int64_t c = cluster[static_cast<std::size_t>(body)];
      if (c >= 0) broken_clusters.insert(c);
      else out[static_cast<std::size_t>(body)] = 1;
    }
  }
  if (!broken_clusters.empty()) {
    for (std::size_t i = 0; i < n; ++i)
      if (cluster[i] >= 0 && broken_clusters.count(cluster[i]) != 0) out[i] = 1;
  }
  return out;
}

}  // namespace tube
