// The `radial` run kind's spec (schemas/radial.schema.json, engine/spec/):
// `{"kind": "radial"}` alone is complete, every default is written out and equals
// the struct's, the orientation names and degrees become an angle, and every bad
// value is reported at its exact pointer.
#include <gtest/gtest.h>

#include <algorithm>
#include <numbers>
#include <string>
#include <vector>

#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

json radial(const json& loading) { return {{"kind", "radial"}, {"radial", loading}}; }

// --- defaults -----------------------------------------------------------------

TEST(SpecRadial, KindAloneIsACompleteSpec) {
  const RunSpec spec = parse_spec(R"({"kind": "radial"})");
  const json& r = spec.resolved;
  EXPECT_EQ(r["kind"], "radial");
  EXPECT_EQ(r["name"], "");
  EXPECT_EQ(r["seed"], 42);
  EXPECT_FALSE(r.contains("threads"));
  EXPECT_FALSE(r.contains("duration"));  // the run ends by itself
  EXPECT_EQ(r["gravity"], json({0, 0, -9.81}));
  EXPECT_EQ(r["radial"]["plate_velocity"], 0.01);
  EXPECT_EQ(r["radial"]["orientation"], "cut_under_plates");
  EXPECT_FALSE(r["radial"].contains("max_displacement"));  // absent = until broken and unloaded
  EXPECT_EQ(r["shell"]["sectors"], 12);
  EXPECT_EQ(r["shell"]["outer_radius"], 8.5e-3);
  EXPECT_EQ(r["shell"]["inner_radius"], 6.1e-3);
  EXPECT_EQ(r["shell"]["length"], 17e-3);
  EXPECT_EQ(r["shell"]["rounding_radius"], 0.5e-3);
  EXPECT_EQ(r["shell"]["density"], 2000);
  EXPECT_EQ(r["contact"]["kn"], 5.5e6);
  // Experiment kinds damp by default (defs contact_experiment, time_experiment).
  EXPECT_EQ(r["contact"]["normal_damping"], 0.1);
  EXPECT_EQ(r["bond"]["kI"], 5.5e6);
  EXPECT_EQ(r["bond"]["kII"], 5.5e6);
  EXPECT_EQ(r["bond"]["fI"], 85);
  EXPECT_EQ(r["bond"]["fII"], 50);
  EXPECT_EQ(r["bond"]["q"], 2);
  EXPECT_FALSE(r["time"].contains("dt"));  // absent = the engine's estimate
  EXPECT_EQ(r["time"]["numerical_damping"], 0.1);
  EXPECT_EQ(r["output"]["snapshot_every"], 0);
  // No duration: a row per inner diameter / 10000 of plate travel,
  // 2 x 6.1 mm / 10000 / 0.01 m/s = 1.22e-4 s.
  EXPECT_NEAR(r["output"]["history_every"].get<double>(), 1.22e-4, 1e-18);

  EXPECT_EQ(spec.kind, RunKind::radial);
  EXPECT_EQ(spec.radial.plate_velocity, 0.01);
  EXPECT_EQ(spec.radial.orientation, "cut_under_plates");
  EXPECT_EQ(spec.radial.orientation_angle, 0);
  EXPECT_FALSE(spec.radial.max_displacement.has_value());
  EXPECT_EQ(spec.radial.gravity, Vec3(0, 0, -9.81));
  EXPECT_EQ(spec.shell.sectors, 12);
  EXPECT_EQ(spec.shell_density, 2000);
  EXPECT_EQ(spec.bond.fI, 85);
  EXPECT_NEAR(spec.output.history_every, 1.22e-4, 1e-18);
  EXPECT_TRUE(spec.scene.bodies.empty());  // the scene part is unused
}

// The schema is the source of the defaults; RadialSpec's initialisers must agree.
TEST(SpecRadial, StructDefaultsEqualSchemaDefaults) {
  const RunSpec spec = parse_spec(R"({"kind": "radial"})");
  const RadialSpec def;
  EXPECT_EQ(spec.radial.plate_velocity, def.plate_velocity);
  EXPECT_EQ(spec.radial.max_displacement, def.max_displacement);
  EXPECT_EQ(spec.radial.orientation, def.orientation);
  EXPECT_EQ(spec.radial.orientation_angle, def.orientation_angle);
  EXPECT_EQ(spec.radial.gravity, def.gravity);
}

TEST(SpecRadial, ResolvedSpecParsesToItself) {
  const RunSpec spec = parse_spec(R"({"kind": "radial", "radial": {"orientation": 15}})");
  EXPECT_EQ(parse_spec(spec.resolved).resolved, spec.resolved);
}

TEST(SpecRadial, UserValuesWin) {
  json doc = radial({{"plate_velocity", 0.05}, {"max_displacement", 0.002}});
  doc["gravity"] = {0, 0, 0};
  doc["shell"] = {{"sectors", 8}};
  doc["contact"] = {{"friction", 0.24}};
  const RunSpec spec = parse_spec(doc);
  EXPECT_EQ(spec.radial.plate_velocity, 0.05);
  ASSERT_TRUE(spec.radial.max_displacement.has_value());
  EXPECT_EQ(*spec.radial.max_displacement, 0.002);
  EXPECT_EQ(spec.radial.gravity, Vec3::Zero());
  EXPECT_EQ(spec.shell.sectors, 8);
  EXPECT_EQ(spec.contact.friction, 0.24);
  EXPECT_EQ(spec.contact.kn, 5.5e6);  // siblings still defaulted
  // A row per max_displacement / 1000 of travel: 2e-6 m / 0.05 m/s.
  EXPECT_NEAR(spec.output.history_every, 4e-5, 1e-18);
  EXPECT_EQ(spec.resolved["output"]["history_every"], spec.output.history_every);
}

TEST(SpecRadial, GivenHistoryIntervalIsKept) {
  json doc = radial(json::object());
  doc["output"] = {{"history_every", 0}};
  EXPECT_EQ(parse_spec(doc).output.history_every, 0);  // 0 = every step, not "absent"
}

// --- orientation ----------------------------------------------------------------

TEST(SpecRadial, NamedOrientations) {
  const RunSpec cut = parse_spec(radial({{"orientation", "cut_under_plates"}}));
  EXPECT_EQ(cut.radial.orientation, "cut_under_plates");
  EXPECT_EQ(cut.radial.orientation_angle, 0);

  const RunSpec sector = parse_spec(radial({{"orientation", "sector_under_plates"}}));
  EXPECT_EQ(sector.radial.orientation, "sector_under_plates");
  EXPECT_DOUBLE_EQ(sector.radial.orientation_angle, std::numbers::pi / 12);
  EXPECT_EQ(sector.resolved["radial"]["orientation"], "sector_under_plates");

  // Half a sector of the spec's own shell.
  json doc = radial({{"orientation", "sector_under_plates"}});
  doc["shell"] = {{"sectors", 8}};
  EXPECT_DOUBLE_EQ(parse_spec(doc).radial.orientation_angle, std::numbers::pi / 8);
}

TEST(SpecRadial, OrientationInDegrees) {
  const RunSpec spec = parse_spec(radial({{"orientation", 15}}));
  EXPECT_DOUBLE_EQ(spec.radial.orientation_angle, 15 * std::numbers::pi / 180);
  EXPECT_EQ(spec.radial.orientation, "15 deg");
  EXPECT_EQ(spec.resolved["radial"]["orientation"], 15);  // kept as given

  const RunSpec neg = parse_spec(radial({{"orientation", -7.5}}));
  EXPECT_DOUBLE_EQ(neg.radial.orientation_angle, -7.5 * std::numbers::pi / 180);
  EXPECT_EQ(neg.radial.orientation, "-7.5 deg");

  EXPECT_EQ(parse_spec(radial({{"orientation", 0}})).radial.orientation_angle, 0);
}

TEST(SpecRadial, BadOrientation) {
  const std::string words =
      "must be one of \"cut_under_plates\", \"sector_under_plates\" or a number";
  for (const json& bad : {json("sideways"), json("Cut_under_plates"), json(true), json({15})}) {
    SCOPED_TRACE(bad.dump());
    const auto e = error_of(radial({{"orientation", bad}}));
    EXPECT_ISSUE(e, "/radial/orientation", words);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->issues().size(), 1u) << dump(e);  // not one per oneOf branch
  }
  EXPECT_ISSUE(error_of(radial({{"orientation", "sideways"}})), "/radial/orientation",
               "(got \"sideways\")");
}

// A named orientation puts the same feature under both plates: an even count.
TEST(SpecRadial, NamedOrientationNeedsAnEvenSectorCount) {
  json doc = radial(json::object());
  doc["shell"] = {{"sectors", 9}};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/radial/orientation", "even number of sectors");
  EXPECT_ISSUE(e, "/radial/orientation", "/shell/sectors is 9");
  doc["radial"]["orientation"] = "sector_under_plates";
  EXPECT_ISSUE(error_of(doc), "/radial/orientation", "even number of sectors");
  doc["radial"]["orientation"] = 20;  // degrees: any count
  EXPECT_NEAR(parse_spec(doc).radial.orientation_angle, 20 * std::numbers::pi / 180, 1e-15);
}

// --- other errors at their pointers -------------------------------------------

TEST(SpecRadial, PlateVelocityMustBePositive) {
  for (double v : {0.0, -0.01}) {
    SCOPED_TRACE(v);
    const auto e = error_of(radial({{"plate_velocity", v}}));
    EXPECT_ISSUE(e, "/radial/plate_velocity", "must be > 0");
    ASSERT_TRUE(e);
    EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  }
  EXPECT_ISSUE(error_of(radial({{"plate_velocity", "fast"}})), "/radial/plate_velocity",
               "must be a positive number");
}

TEST(SpecRadial, MaxDisplacement) {
  EXPECT_ISSUE(error_of(radial({{"max_displacement", 0}})), "/radial/max_displacement",
               "must be > 0");
  EXPECT_ISSUE(error_of(radial({{"max_displacement", -1e-3}})), "/radial/max_displacement",
               "must be > 0");
  // Beyond the safety limit that stops every run, the shell's inner diameter.
  const auto e = error_of(radial({{"max_displacement", 0.013}}));
  EXPECT_ISSUE(e, "/radial/max_displacement", "inner diameter 2 * inner_radius = 0.0122 m");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  EXPECT_EQ(parse_spec(radial({{"max_displacement", 0.0122}})).radial.max_displacement, 0.0122);
}

TEST(SpecRadial, UnknownKeys) {
  const auto e = error_of(radial({{"speed", 0.01}}));
  EXPECT_ISSUE(e, "/radial/speed", "unknown key 'speed'");
  EXPECT_ISSUE(e, "/radial/speed", "plate_velocity");  // the allowed keys are listed
  // A scene's keys are not a radial run's.
  for (const char* key : {"bodies", "walls", "shells", "clusters", "deposition"}) {
    json doc = radial(json::object());
    doc[key] = json::array();
    EXPECT_ISSUE(error_of(doc), std::string("/") + key, "unknown key");
  }
}

TEST(SpecRadial, DurationIsNotAKey) {
  json doc = radial(json::object());
  doc["duration"] = 0.1;
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/duration", "unknown key 'duration'");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
}

TEST(SpecRadial, RadialMustBeAnObject) {
  EXPECT_ISSUE(error_of(radial(0.01)), "/radial", "must be an object");
}

TEST(SpecRadial, SharedSettingsAreChecked) {
  json doc = radial(json::object());
  doc["contact"] = {{"kn", -1}};
  doc["shell"] = {{"sectors", 2}};
  doc["gravity"] = {0, 0};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/contact/kn", "must be > 0");
  EXPECT_ISSUE(e, "/shell/sectors", "must be >= 3");
  EXPECT_ISSUE(e, "/gravity", "must be an array of 3 numbers (has 2)");
}

// --- schema and example -----------------------------------------------------------

TEST(SpecRadial, ServedSchema) {
  const auto kinds = run_kinds();
  EXPECT_NE(std::find(kinds.begin(), kinds.end(), "radial"), kinds.end());
  const json schema = json::parse(schema_text("radial"));
  EXPECT_EQ(schema["properties"]["kind"]["const"], "radial");
  EXPECT_FALSE(schema["properties"].contains("duration"));
  EXPECT_EQ(schema["required"], json({"kind"}));
  EXPECT_TRUE(schema["definitions"].contains("shell"));  // shared defs inlined
  EXPECT_EQ(schema_text("radial").find("defs.schema.json"), std::string::npos);
  const json& loading = schema["definitions"]["radial"]["properties"];
  EXPECT_EQ(loading["plate_velocity"]["default"], 0.01);
  EXPECT_EQ(loading["orientation"]["default"], "cut_under_plates");
  EXPECT_FALSE(loading["max_displacement"].contains("default"));
}

TEST(SpecRadial, DefaultExample) {
  const RunSpec spec = parse_spec(read_file(kExamples / "radial_default.json"));
  EXPECT_EQ(spec.kind, RunKind::radial);
  EXPECT_FALSE(spec.name.empty());
  EXPECT_EQ(spec.radial.orientation, "cut_under_plates");
  EXPECT_EQ(spec.radial.plate_velocity, 0.01);
}

}  // namespace
}  // namespace tube
