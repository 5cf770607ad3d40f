// The physics tests' fixture itself (physics_util.hpp): a World that reported a
// problem fails its test at TearDown, unless the test said it provokes it.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cmath>

#include "physics_util.hpp"

namespace tube::phys {
namespace {

// One PhysicsTest run by hand (SetUp, a body, TearDown): a sphere whose velocity
// is NaN, so its World counts a non-finite state at the first step.
struct HandRun : PhysicsTest {
  void TestBody() override {}
  void run(bool expected) {
    SetUp();
    {
      TestWorld w(base_settings(5.5e6, 1e-6));
      if (expected) w.expect_problems("the NaN is the point");
      add_free_body(w, w.add_shape(make_sphere(0.01)), 2000, Vec3::Zero(), Vec3(NAN, 0, 0));
      w.step();
      EXPECT_GT(w.diagnostics().non_finite, 0);
    }
    TearDown();
  }
};

void run_unexpected() { HandRun().run(false); }
void run_expected() { HandRun().run(true); }

TEST(PhysicsFixture, TearDownFailsATestWhoseWorldReportedAProblem) {
  EXPECT_NONFATAL_FAILURE(run_unexpected(), "reported a problem: non_finite=");
}

TEST(PhysicsFixture, ExpectedProblemsAreNoFailure) { run_expected(); }

// A World made outside a PhysicsTest would go unchecked: that is a failure itself.
void world_outside_a_fixture() { TestWorld w(base_settings(5.5e6, 1e-6)); }

TEST(PhysicsFixture, AWorldOutsideAPhysicsTestFails) {
  EXPECT_NONFATAL_FAILURE(world_outside_a_fixture(), "outside a phys::PhysicsTest");
}

}  // namespace
}  // namespace tube::phys
