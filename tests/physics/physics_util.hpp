// The fixture and small helpers shared by the physics tests (tests/physics/*_test.cpp):
// the "no silent problem" check every test gets at TearDown (STYLE.md 11), scene
// set-up in one line, relative errors.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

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

// ---- No silent problems (STYLE.md 11; MuJoCo's test fixtures fail any test whose
// model warned). A World counts its problems (World::diagnostics(): non-finite
// state, contacts deeper than max_overlap, contacts lost by a list rebuild) instead
// of stopping. Every World a physics test makes is watched, and PhysicsTest's
// TearDown fails the test when any watched World reported one:
//   - a World the test constructs is a TestWorld (a World with a watch);
//   - a World built elsewhere (build_scene) gets a ProblemWatch declared after it;
//   - a test that provokes a problem on purpose says so, with the reason:
//     w.expect_problems("why"). Its problems are then not failures.
// A watch reports when it ends (the World is still alive then) or, when it outlives
// the test body, at TearDown. A watch made outside a PhysicsTest is itself a failure:
// nothing would check it.

class ProblemWatch;

namespace detail {
struct WatchRegistry {
  bool in_test = false;                // between PhysicsTest::SetUp and TearDown
  int made = 0;                        // watches made in this test (their labels)
  std::vector<ProblemWatch*> live;
  std::vector<std::string> problems;   // reports of the watches that have ended
};
inline WatchRegistry& registry() {
  static WatchRegistry r;
  return r;
}
}  // namespace detail

inline std::string describe_problems(const Diagnostics& d) {
  std::ostringstream os;
  os << "non_finite=" << d.non_finite << " excessive_overlaps=" << d.excessive_overlaps
     << " lost_contacts=" << d.lost_contacts << ", first at step " << d.first_step << " (t = " << d.first_time
     << " s): " << d.first_what;
  return os.str();
}

class ProblemWatch {
 public:
  explicit ProblemWatch(const World& w) : w_(w), label_(++detail::registry().made) {
    if (!detail::registry().in_test) {
      ADD_FAILURE() << "a World watched outside a phys::PhysicsTest: nothing would check its problems "
                       "(make the test a TEST_F of a suite that is a phys::PhysicsTest)";
    }
    detail::registry().live.push_back(this);
  }
  ProblemWatch(const ProblemWatch&) = delete;
  ProblemWatch& operator=(const ProblemWatch&) = delete;
  ~ProblemWatch() {
    if (std::string r = report(); !r.empty()) detail::registry().problems.push_back(std::move(r));
    auto& live = detail::registry().live;
    live.erase(std::remove(live.begin(), live.end(), this), live.end());
  }

  // The World's problems are the point of the test: `why` says why.
  void expect_problems(std::string why) { expected_ = std::move(why); }
  // What TearDown reports: "" while the World is clean or its problems expected.
  std::string report() const {
    if (!w_.diagnostics().any() || !expected_.empty()) return "";
    return "World #" + std::to_string(label_) + " of this test reported a problem: " +
           describe_problems(w_.diagnostics()) +
           " (a test that provokes it on purpose says so: expect_problems(\"why\"))";
  }

 private:
  const World& w_;
  int label_;
  std::string expected_;
};

// A World watched from its construction to its end.
class TestWorld : public World {
 public:
  explicit TestWorld(const WorldSettings& s) : World(s), watch_(*this) {}
  void expect_problems(std::string why) { watch_.expect_problems(std::move(why)); }

 private:
  ProblemWatch watch_;
};

// The fixture of every physics test: TEST_F(Suite, ...) with `using Suite =
// phys::PhysicsTest;` (or a fixture class derived from it), so that the suite and
// test names, hence ctest's, stay those of a plain TEST.
class PhysicsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    detail::WatchRegistry& r = detail::registry();
    r = detail::WatchRegistry{};
    r.in_test = true;
  }
  void TearDown() override {
    detail::WatchRegistry& r = detail::registry();
    for (const ProblemWatch* w : r.live) {
      if (std::string rep = w->report(); !rep.empty()) r.problems.push_back(std::move(rep));
    }
    for (const std::string& p : r.problems) ADD_FAILURE() << p;
    r.problems.clear();
    r.in_test = false;
  }
};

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
