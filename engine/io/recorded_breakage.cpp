#include "io/recorded_breakage.hpp"

#include <map>

#include "io/fragments.hpp"

namespace tube {

RecordedBreakage recorded_breakage(const Snapshot& s, const BondTable& bonds) {
  const std::size_t n = s.position.size();
  RecordedBreakage b;
  if (bonds.body_a.empty()) {
    // No bonds recorded (a run of rigid or loose bodies): a cluster is one piece,
    // numbered as fragment_labels would, in order of its lowest body.
    std::map<std::int64_t, std::int64_t> label;
    b.fragment.resize(n);
    std::int64_t next = 0;
    for (std::size_t k = 0; k < n; ++k) {
      b.fragment[k] = s.cluster[k] >= 0 ? label.emplace(s.cluster[k], next).first->second : next;
      if (b.fragment[k] == next) ++next;
    }
    b.broken.assign(n, 0);
  } else if (s.fragment && s.broken) {
    b.fragment = *s.fragment;
    b.broken = *s.broken;
  } else {
    const std::vector<std::int8_t> intact =
        s.bond_state ? *s.bond_state : std::vector<std::int8_t>(bonds.body_a.size(), 1);
    b.fragment = fragment_labels(n, bonds.body_a, bonds.body_b, intact);
    b.broken = broken_flags(s.cluster, bonds.body_a, bonds.body_b, intact);
  }
  // Every body of a broken cluster carries the flag, so any one of them tells.
  std::map<std::int64_t, bool> cluster_broken;
  for (std::size_t k = 0; k < n; ++k) {
    if (s.cluster[k] < 0) continue;
    bool& br = cluster_broken[s.cluster[k]];
    br = br || b.broken[k] != 0;
  }
  b.clusters = static_cast<int>(cluster_broken.size());
  for (const auto& [c, br] : cluster_broken) b.clusters_broken += br ? 1 : 0;
  return b;
}

}  // namespace tube
