// History observers: compute one row of the run history from the World
// (DESIGN.md section 7 names the columns). Observers compute; sinks write.
#pragma once

#include <string>
#include <vector>

#include "quantities.hpp"  // history_unit(): every column's unit, schemas/quantities.json
#include "spec/run_kinds.hpp"
#include "world/world.hpp"

namespace tube {

// The columns of a kind as spec/run_kinds.hpp lists them (the common ones, then the
// kind's own), with their units; the kind's driver writes its values in that order.
void add_columns(RunKind kind, std::vector<std::string>& names, std::vector<std::string>& units);

// The values of the columns every run writes first (common_history_columns()):
// step, time, kinetic_energy (J), contacts (active), bonds_broken_fraction (broken
// / all bonds, 0 without bonds), clusters_broken_fraction (clusters with a broken
// interface / all clusters), fragments (connected components of the intact-bond
// graph, unbonded bodies counting one each).
void add_common_values(const World& world, std::vector<double>& row);

class SceneHistory {
 public:
  // The common columns, then wall_<name>_fx/_fy/_fz for every wall (force the
  // bodies exert on it, N) and body_<i>_fx/_fy/_fz for every driven body
  // (contact force on it, N).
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
