// History observer: computes one row of the run history from the World
// (DESIGN.md section 7 names the columns). Observers compute; sinks write.
#pragma once

#include <string>
#include <vector>

#include "world/world.hpp"

namespace tube {

class SceneHistory {
 public:
  // Columns: step, time, kinetic_energy, contacts, bonds_broken_fraction,
  // clusters_broken_fraction, fragments; then wall_<name>_fx/_fy/_fz for every
  // wall (force the bodies exert on it, N) and body_<i>_fx/_fy/_fz for every
  // driven body (contact force on it, N).
  SceneHistory(const World& world, std::vector<int> driven_bodies);

  const std::vector<std::string>& names() const { return names_; }
  const std::vector<std::string>& units() const { return units_; }
  std::vector<double> row(const World& world) const;

 private:
  std::vector<int> driven_;
  std::vector<std::string> names_;
  std::vector<std::string> units_;
};

}  // namespace tube
