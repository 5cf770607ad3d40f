#include "observe/void_ratios.hpp"

#include "observe/breakage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace tube {

SampleVolumes::SampleVolumes(const World& w, double mould_diameter, const ShellGeometry& g)
    : mould_radius(0.5 * mould_diameter),
      envelope(M_PI * g.outer_radius * g.outer_radius * g.length),
      cluster_solid(w.cluster_count(), 0.0) {
  for (int b = 0; b < w.body_count(); ++b) {
    solid += w.volume(b);
    if (w.cluster(b) >= 0) cluster_solid[w.cluster(b)] += w.volume(b);
  }
}

double SampleVolumes::area() const { return M_PI * mould_radius * mould_radius; }

double SampleVolumes::hollow(const World& w) const {
  const std::vector<std::uint8_t> broken = broken_cluster_flags(w);
  double v = 0;
  for (size_t c = 0; c < cluster_solid.size(); ++c)
    if (!broken[c]) v += envelope - cluster_solid[c];
  return v;
}

double SampleVolumes::e(double height) const { return (area() * height - solid) / solid; }

double SampleVolumes::e_star(const World& w, double height) const {
  const double vstar = hollow(w);
  return (area() * height - solid - vstar) / (solid + vstar);
}

double SampleVolumes::cluster_void_ratio() const {
  double shell_solid = 0;
  for (double v : cluster_solid) shell_solid += v;
  shell_solid /= std::max<size_t>(1, cluster_solid.size());
  return envelope / shell_solid - 1;
}

double eq33_void_ratio_star(double e, double d, double E0) {
  const double k = (1 - std::clamp(d, 0.0, 1.0)) * E0;
  return (e - k) / (1 + k);
}

}  // namespace tube
