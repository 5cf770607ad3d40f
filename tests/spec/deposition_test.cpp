// The `deposition` run kind's spec (schemas/deposition.schema.json,
// engine/spec/): a preset fills its sample's mould and shell count, the
// seating plate that measures h0 is on by default, and the deposition's wall
// friction defaults to its shell friction (one friction coefficient for the whole
// deposition, paper section 3.1), written into the resolved spec.
#include <gtest/gtest.h>

#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

TEST(SpecDeposition, PresetSixIsTableOnesSampleSix) {
  const RunSpec spec = parse_spec(R"({"kind": "deposition", "deposition": {"preset": 6}})");
  EXPECT_EQ(spec.deposition.clusters, 203);
  EXPECT_DOUBLE_EQ(spec.deposition.mould_diameter, 0.11);
  EXPECT_EQ(spec.resolved["deposition"]["clusters"], 203);
  EXPECT_EQ(spec.resolved["deposition"]["mould_diameter"], 0.11);
}

TEST(SpecDeposition, SeatingPlateMeasuresH0ByDefault) {
  const RunSpec spec = parse_spec(R"({"kind": "deposition"})");
  EXPECT_DOUBLE_EQ(spec.deposition.seating_stress, 1000);
  EXPECT_DOUBLE_EQ(spec.deposition.seating_velocity, 0.05);
  EXPECT_EQ(spec.resolved["deposition"]["seating_stress"], 1000);
  const RunSpec off = parse_spec(R"({"kind": "deposition", "deposition": {"seating_stress": 0}})");
  EXPECT_DOUBLE_EQ(off.deposition.seating_stress, 0);
  EXPECT_TRUE(has_issue(error_of(json{{"kind", "deposition"}, {"deposition", {{"seating_stress", -1}}}}),
                        "/deposition/seating_stress"));
  EXPECT_TRUE(has_issue(error_of(json{{"kind", "deposition"}, {"deposition", {{"seating_velocity", 0}}}}),
                        "/deposition/seating_velocity"));
  // The seated rest's stress test: at every step by default, or on the window's average.
  EXPECT_FALSE(spec.deposition.seating_window_mean);
  EXPECT_EQ(spec.resolved["deposition"]["seating_test"], "every_step");
  const RunSpec mean = parse_spec(R"({"kind": "deposition", "deposition": {"seating_test": "window_mean"}})");
  EXPECT_TRUE(mean.deposition.seating_window_mean);
  EXPECT_TRUE(has_issue(error_of(json{{"kind", "deposition"}, {"deposition", {{"seating_test", "mean"}}}}),
                        "/deposition/seating_test"));
}

TEST(SpecDeposition, WallFrictionDefaultsToTheDepositionFriction) {
  const RunSpec spec = parse_spec(R"({"kind": "deposition", "deposition": {"friction": 0.12}})");
  EXPECT_DOUBLE_EQ(spec.deposition.friction, 0.12);
  EXPECT_DOUBLE_EQ(spec.deposition.wall_friction, 0.12);
  EXPECT_EQ(spec.resolved["deposition"]["wall_friction"], 0.12);
  // Not the compression's: contact.wall_friction keeps its own default.
  EXPECT_DOUBLE_EQ(spec.contact.wall_friction, 0.3);
  const RunSpec given =
      parse_spec(R"({"kind": "deposition", "deposition": {"friction": 0.12, "wall_friction": 0.5}})");
  EXPECT_DOUBLE_EQ(given.deposition.wall_friction, 0.5);
  // The resolved spec parses to itself.
  EXPECT_EQ(parse_spec(given.resolved.dump()).resolved, given.resolved);
  // An inline deposition of an oedometer too.
  const RunSpec oed = parse_spec(
      R"({"kind": "oedometer", "oedometer": {"sample": {"deposition": {"friction": 0.05}}}})");
  EXPECT_DOUBLE_EQ(oed.oedometer.deposition.wall_friction, 0.05);
  EXPECT_EQ(oed.resolved["oedometer"]["sample"]["deposition"]["wall_friction"], 0.05);
  EXPECT_TRUE(has_issue(error_of(json{{"kind", "deposition"}, {"deposition", {{"wall_friction", -0.1}}}}),
                        "/deposition/wall_friction"));
}

// contact.friction acts in a scene and a radial run only; a deposition and an
// oedometer have their own frictions, so a value there is refused by name
// instead of being silently ignored (the default passes: resolved specs carry it).
TEST(SpecDeposition, ContactFrictionOfADepositionOrAnOedometerIsRefusedNamingTheirOwn) {
  const auto dep = error_of(json{{"kind", "deposition"}, {"contact", {{"friction", 0.45}}}});
  EXPECT_ISSUE(dep, "/contact/friction", "set deposition.friction");
  const auto oed = error_of(json{{"kind", "oedometer"},
                                 {"contact", {{"friction", 0.45}}},
                                 {"oedometer", {{"sample", {{"file", "x.h5"}}}}}});
  EXPECT_ISSUE(oed, "/contact/friction", "set oedometer.friction");
  // The default, and a resolved spec holding it, pass; so does the oedometer's own key.
  const RunSpec ok = parse_spec(
      R"({"kind": "oedometer", "contact": {"friction": 0.3},
          "oedometer": {"friction": 0.45, "sample": {"file": "x.h5"}}})");
  EXPECT_DOUBLE_EQ(ok.oedometer.friction, 0.45);
  EXPECT_EQ(parse_spec(ok.resolved.dump()).resolved, ok.resolved);
  // A radial run's friction is contact.friction.
  EXPECT_DOUBLE_EQ(parse_spec(R"({"kind": "radial", "contact": {"friction": 0.45}})").contact.friction,
                   0.45);
}

}  // namespace
}  // namespace tube
