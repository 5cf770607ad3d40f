#include "observe/breakage.hpp"

#include <algorithm>

namespace tube {

std::vector<std::uint8_t> broken_cluster_flags(const World& w) {
  std::vector<std::uint8_t> broken(static_cast<std::size_t>(w.cluster_count()), 0);
  for (const BondInterface& f : w.interfaces())
    if (!f.intact && w.cluster(f.a) >= 0) broken[static_cast<std::size_t>(w.cluster(f.a))] = 1;
  return broken;
}

double clusters_broken_fraction(const World& w) {
  const int n = w.cluster_count();
  if (n <= 0) return 0.0;
  const std::vector<std::uint8_t> broken = broken_cluster_flags(w);
  return static_cast<double>(std::count(broken.begin(), broken.end(), 1)) / n;
}

double bonds_broken_fraction(const World& w) {
  const double n = static_cast<double>(w.bonds().size());
  return n > 0 ? static_cast<double>(w.broken_bonds()) / n : 0.0;
}

}  // namespace tube
