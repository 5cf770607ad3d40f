// Void ratios of a sample in a mould (DESIGN.md section 2, paper Eqs. 3.1-3.3):
//   e  = (V_tot - V_s) / V_s                              (Eq. 3.1)
//   e* = (V_tot - V_s - V*) / (V_s + V*)                  (Eq. 3.2)
//        V* = sum over intact clusters of (pi R_ext^2 L - V_s,cluster), the hollow
//        of the tubes still closed
//   e* = (e - (1 - d) E0) / (1 + (1 - d) E0)              (Eq. 3.3, the model)
// The engine's one implementation of each: the deposition's and the oedometer's
// history columns and summaries use them, and the server and the web page read
// those columns (void_ratio, void_ratio_star, void_ratio_star_eq33*) and E0 from the
// run's output instead of computing their own.
#pragma once

#include <vector>

#include "geometry/shape.hpp"
#include "world/world.hpp"

namespace tube {

struct SampleVolumes {
  double mould_radius = 0;            // m
  double envelope = 0;                // pi R_ext^2 L of one shell (m^3)
  double solid = 0;                   // V_s: all bodies (m^3)
  std::vector<double> cluster_solid;  // V_s of each cluster (m^3)

  SampleVolumes(const World& w, double mould_diameter, const ShellGeometry& g);
  double area() const;  // the mould's cross-section (m^2)
  // V* of the clusters with no broken interface (m^3).
  double hollow(const World& w) const;
  // e (Eq. 3.1) and e* (Eq. 3.2) of the sample at `height` (m) in the mould.
  double e(double height) const;
  double e_star(const World& w, double height) const;
  // E0 = (pi R_ext^2 L - V_s,cluster) / V_s,cluster of the mean cluster: the cluster
  // void ratio of Eq. 3.3.
  double cluster_void_ratio() const;
};

// Paper Eq. 3.3: e* from e, the broken-cluster fraction d (clamped to [0, 1]) and
// the cluster void ratio E0.
double eq33_void_ratio_star(double e, double d, double E0);

}  // namespace tube
