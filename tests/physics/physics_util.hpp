// Small helpers shared by the analytic physics tests (tests/physics/core_*_test.cpp):
// scene set-up in one line, relative errors, and the "no silent problem" check
// every test ends with (STYLE.md 11).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <omp.h>

#include "world/world.hpp"

namespace tube::phys {

inline constexpr double kPi = std::numbers::pi;

inline double rel_err(double measured, double expected) {
  return std::abs(measured - expected) / std::abs(expected);
}

// Scenes of a handful of bodies gain nothing from threads, and on a loaded
// machine (ctest -j, other builds) every OpenMP barrier of the ~8 parallel regions
// per step can cost a context switch (measured: 5 ms per step with 2 threads under
// load against 20 us on one). A test file opts in to one thread with
//   const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);
// core_threads_test.cpp does not: it sets the thread count itself.
class SerialScenes : public ::testing::Environment {
 public:
  void SetUp() override { omp_set_num_threads(1); }
};

// Elastic, frictionless, gravity-free settings: the base every test starts from
// and then changes explicitly, so no paper default leaks into an analytic check.
inline WorldSettings base_settings(double kn, double dt) {
  WorldSettings s;
  s.kn = kn;
  s.kt = kn;
  s.friction = 0;
  s.wall_friction = 0;
  s.normal_damping = 0;
  s.numerical_damping = 0;
  s.dt = dt;
  s.gravity = Vec3::Zero();
  return s;
}

inline Wall plane_wall(const std::string& name, const Vec3& point, const Vec3& normal) {
  Wall w;
  w.kind = Wall::Kind::plane;
  w.name = name;
  w.point = point;
  w.normal = normal.normalized();
  return w;
}

inline int add_free_body(World& w, int shape, double density, const Vec3& x,
                         const Vec3& v = Vec3::Zero(), const Vec3& omega = Vec3::Zero(),
                         const Quat& q = Quat::Identity()) {
  return w.add_body(shape, density, x, q, v, omega, false);
}

// Every test must end clean: no non-finite state, no excessive overlap, no
// contact lost by a neighbour-list rebuild.
inline void expect_clean(const World& w) {
  const Diagnostics& d = w.diagnostics();
  EXPECT_FALSE(d.any()) << "diagnostics: non_finite=" << d.non_finite
                        << " excessive_overlaps=" << d.excessive_overlaps
                        << " lost_contacts=" << d.lost_contacts << " first at step "
                        << d.first_step << ": " << d.first_what;
}

inline double total_energy(const World& w) {
  return w.kinetic_energy() + w.potential_energy() + w.elastic_energy();
}

// Count of active wall contacts.
inline int active_wall_contacts(const World& w) {
  int n = 0;
  for (const WallContact& c : w.wall_contacts()) n += c.active ? 1 : 0;
  return n;
}

}  // namespace tube::phys
