#include "observe/history.hpp"

namespace tube {

SceneHistory::SceneHistory(const World& world, std::vector<int> driven_bodies)
    : driven_(std::move(driven_bodies)) {
  auto add = [&](std::string name, std::string unit) {
    names_.push_back(std::move(name));
    units_.push_back(std::move(unit));
  };
  add("step", "");
  add("time", "s");
  add("kinetic_energy", "J");
  add("contacts", "");
  add("bonds_broken_fraction", "");
  add("clusters_broken_fraction", "");
  add("fragments", "");
  for (const Wall& w : world.walls()) {
    for (const char* c : {"fx", "fy", "fz"}) add("wall_" + w.name + "_" + c, "N");
  }
  for (int b : driven_) {
    for (const char* c : {"fx", "fy", "fz"}) add("body_" + std::to_string(b) + "_" + c, "N");
  }
}

std::vector<double> SceneHistory::row(const World& world) const {
  std::vector<double> r;
  r.reserve(names_.size());
  r.push_back(static_cast<double>(world.step_count()));
  r.push_back(world.time());
  r.push_back(world.kinetic_energy());
  r.push_back(static_cast<double>(world.stats().active_contacts));
  // No bonds in a plain scene yet: nothing broken, every body its own fragment.
  r.push_back(0.0);
  r.push_back(0.0);
  r.push_back(static_cast<double>(world.body_count()));
  for (const Wall& w : world.walls()) {
    for (int k = 0; k < 3; ++k) r.push_back(w.force[k]);
  }
  for (int b : driven_) {
    for (int k = 0; k < 3; ++k) r.push_back(world.contact_force(b)[k]);
  }
  return r;
}

}  // namespace tube
