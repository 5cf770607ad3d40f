#include "observe/history.hpp"

#include "observe/breakage.hpp"

namespace tube {

void add_columns(RunKind kind, std::vector<std::string>& names, std::vector<std::string>& units) {
  for (const std::string& name : history_columns(kind)) {
    names.push_back(name);
    units.push_back(history_unit(name));  // schemas/quantities.json
  }
}

void add_common_values(const World& world, std::vector<double>& r) {
  r.push_back(static_cast<double>(world.step_count()));
  r.push_back(world.time());
  r.push_back(world.kinetic_energy());
  r.push_back(static_cast<double>(world.stats().active_contacts));
  r.push_back(bonds_broken_fraction(world));
  r.push_back(clusters_broken_fraction(world));
  r.push_back(static_cast<double>(world.fragment_count()));
}

SceneHistory::SceneHistory(const World& world, std::vector<int> driven_bodies)
    : driven_(std::move(driven_bodies)) {
  add_columns(RunKind::scene, names_, units_);
  auto add = [&](std::string name) {
    units_.push_back(history_unit(name));
    names_.push_back(std::move(name));
  };
  for (const Wall& w : world.walls()) {
    for (const char* c : {"fx", "fy", "fz"}) add("wall_" + w.name + "_" + c);
  }
  for (int b : driven_) {
    for (const char* c : {"fx", "fy", "fz"}) add("body_" + std::to_string(b) + "_" + c);
  }
}

std::vector<double> SceneHistory::row(const World& world) const {
  std::vector<double> r;
  r.reserve(names_.size());
  add_common_values(world, r);
  for (const Wall& w : world.walls()) {
    for (int k = 0; k < 3; ++k) r.push_back(w.force[k]);
  }
  for (int b : driven_) {
    for (int k = 0; k < 3; ++k) r.push_back(world.contact_force(b)[k]);
  }
  return r;
}

}  // namespace tube
