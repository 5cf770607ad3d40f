// Run-spec parsing and validation (engine/spec/parse.hpp): defaults come from the
// schemas and match the structs, and every bad input is reported at its exact JSON
// pointer (the example specs: examples_test.cpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <set>
#include <string>

#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

json minimal() { return {{"kind", "scene"}, {"duration", 0.5}}; }

json sphere_body(double radius = 0.005) {
  return {{"shape", {{"sphere", {{"radius", radius}}}}}, {"position", {0, 0, 0}}};
}

json floor_wall(const std::string& name = "floor") {
  return {{"name", name}, {"plane", {{"point", {0, 0, 0}}, {"normal", {0, 0, 1}}}}};
}

// --- defaults -----------------------------------------------------------------

TEST(SpecParse, MinimalSceneGetsEveryDefault) {
  const RunSpec spec = parse_spec(R"({"kind": "scene", "duration": 0.5})");
  const json& r = spec.resolved;
  EXPECT_EQ(r["kind"], "scene");
  EXPECT_EQ(r["name"], "");
  EXPECT_EQ(r["seed"], 42);
  EXPECT_FALSE(r.contains("threads"));
  EXPECT_EQ(r["gravity"], json({0, 0, -9.81}));
  EXPECT_EQ(r["contact"]["kn"], 5.5e6);
  EXPECT_EQ(r["contact"]["kt"], 5.5e6);
  EXPECT_EQ(r["contact"]["friction"], 0.3);
  EXPECT_EQ(r["contact"]["wall_friction"], 0.3);
  EXPECT_EQ(r["contact"]["normal_damping"], 0);
  EXPECT_EQ(r["bond"]["fI"], 85);
  EXPECT_EQ(r["bond"]["fII"], 50);
  EXPECT_EQ(r["bond"]["q"], 2);
  EXPECT_EQ(r["bond"]["weibull_modulus"], 0);
  EXPECT_FALSE(r["time"].contains("dt"));  // absent = the engine's estimate
  EXPECT_EQ(r["time"]["numerical_damping"], 0);
  EXPECT_DOUBLE_EQ(r["output"]["history_every"].get<double>(), 0.5 / 1000);
  EXPECT_EQ(r["output"]["snapshot_every"], 0);
  EXPECT_EQ(r["output"]["mesh"], true);
  EXPECT_EQ(r["shell"]["outer_radius"], 8.5e-3);
  EXPECT_EQ(r["shell"]["inner_radius"], 6.1e-3);
  EXPECT_EQ(r["shell"]["length"], 17e-3);
  EXPECT_EQ(r["shell"]["sectors"], 12);
  EXPECT_EQ(r["shell"]["rounding_radius"], 0.5e-3);
  EXPECT_EQ(r["shell"]["density"], 2000);
  EXPECT_EQ(r["bodies"], json::array());
  EXPECT_EQ(r["walls"], json::array());

  EXPECT_EQ(spec.kind, RunKind::scene);
  EXPECT_EQ(spec.seed, 42u);
  EXPECT_EQ(spec.threads, 0);
  EXPECT_DOUBLE_EQ(spec.scene.duration, 0.5);
  EXPECT_DOUBLE_EQ(spec.output.history_every, 5e-4);
  EXPECT_FALSE(spec.time.dt.has_value());
  EXPECT_DOUBLE_EQ(spec.contact.kn, 5.5e6);
  EXPECT_DOUBLE_EQ(spec.scene.gravity.z(), -9.81);
  EXPECT_EQ(spec.shell.sectors, 12);
  EXPECT_TRUE(spec.scene.bodies.empty());
}

TEST(SpecParse, BodyAndWallDefaults) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["walls"] = {floor_wall()};
  const RunSpec spec = parse_spec(doc);
  const json& b = spec.resolved["bodies"][0];
  EXPECT_EQ(b["density"], 2000);
  EXPECT_EQ(b["orientation"], json({1, 0, 0, 0}));
  EXPECT_EQ(b["velocity"], json({0, 0, 0}));
  EXPECT_EQ(b["angular_velocity"], json({0, 0, 0}));
  EXPECT_EQ(b["driven"], false);
  EXPECT_EQ(spec.resolved["walls"][0]["velocity"], json({0, 0, 0}));
}

// The schemas are the single source of defaults; the struct initialisers in
// spec.hpp exist for code that builds a RunSpec by hand and must agree.
TEST(SpecParse, StructDefaultsEqualSchemaDefaults) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["walls"] = {floor_wall()};
  const RunSpec spec = parse_spec(doc);
  const RunSpec def;

  EXPECT_EQ(spec.name, def.name);
  EXPECT_EQ(spec.seed, def.seed);
  EXPECT_EQ(spec.threads, def.threads);
  EXPECT_EQ(spec.contact.kn, def.contact.kn);
  EXPECT_EQ(spec.contact.kt, def.contact.kt);
  EXPECT_EQ(spec.contact.friction, def.contact.friction);
  EXPECT_EQ(spec.contact.wall_friction, def.contact.wall_friction);
  EXPECT_EQ(spec.contact.normal_damping, def.contact.normal_damping);
  EXPECT_EQ(spec.bond.kI, def.bond.kI);
  EXPECT_EQ(spec.bond.kII, def.bond.kII);
  EXPECT_EQ(spec.bond.fI, def.bond.fI);
  EXPECT_EQ(spec.bond.fII, def.bond.fII);
  EXPECT_EQ(spec.bond.q, def.bond.q);
  EXPECT_EQ(spec.bond.weibull_modulus, def.bond.weibull_modulus);
  EXPECT_EQ(spec.time.dt, def.time.dt);
  EXPECT_EQ(spec.time.numerical_damping, def.time.numerical_damping);
  // history_every has no fixed default (duration / 1000).
  EXPECT_EQ(spec.output.snapshot_every, def.output.snapshot_every);
  EXPECT_EQ(spec.output.mesh, def.output.mesh);
  EXPECT_EQ(spec.shell.outer_radius, def.shell.outer_radius);
  EXPECT_EQ(spec.shell.inner_radius, def.shell.inner_radius);
  EXPECT_EQ(spec.shell.length, def.shell.length);
  EXPECT_EQ(spec.shell.sectors, def.shell.sectors);
  EXPECT_EQ(spec.shell.rounding_radius, def.shell.rounding_radius);
  EXPECT_EQ(spec.shell_density, def.shell_density);
  EXPECT_EQ(spec.scene.gravity, def.scene.gravity);

  const BodySpec body_def;
  const BodySpec& body = spec.scene.bodies.at(0);
  EXPECT_EQ(body.density, body_def.density);
  EXPECT_EQ(body.orientation.coeffs(), body_def.orientation.coeffs());
  EXPECT_EQ(body.velocity, body_def.velocity);
  EXPECT_EQ(body.angular_velocity, body_def.angular_velocity);
  EXPECT_EQ(body.driven, body_def.driven);
  EXPECT_EQ(spec.scene.walls.at(0).velocity, WallSpec{}.velocity);
}

TEST(SpecParse, ResolvedSpecParsesToItself) {
  const RunSpec spec = parse_spec(read_file(kExamples / "scene_polyhedron.json"));
  EXPECT_EQ(parse_spec(spec.resolved).resolved, spec.resolved);
}

TEST(SpecParse, UserValuesWinOverDefaults) {
  json doc = minimal();
  doc["contact"] = {{"kn", 1e5}};
  doc["time"] = {{"dt", 1e-7}};
  doc["output"] = {{"history_every", 0}};
  doc["threads"] = 3;
  doc["seed"] = 7;
  const RunSpec spec = parse_spec(doc);
  EXPECT_EQ(spec.contact.kn, 1e5);
  EXPECT_EQ(spec.contact.kt, 5.5e6);  // sibling keys still defaulted
  EXPECT_EQ(spec.time.dt, 1e-7);
  EXPECT_EQ(spec.output.history_every, 0);  // 0 = every step, not "absent"
  EXPECT_EQ(spec.threads, 3);
  EXPECT_EQ(spec.seed, 7u);
}

// --- struct contents ------------------------------------------------------------

TEST(SpecParse, ExamplePolyhedronFillsTheStructs) {
  const RunSpec spec = parse_spec(read_file(kExamples / "scene_polyhedron.json"));
  ASSERT_EQ(spec.scene.bodies.size(), 2u);
  const BodySpec& tet = spec.scene.bodies[0];
  EXPECT_EQ(tet.shape.kind, ShapeSpec::Kind::polyhedron);
  ASSERT_EQ(tet.shape.vertices.size(), 4u);
  EXPECT_EQ(tet.shape.vertices[1], Vec3(0.01, 0, 0));
  ASSERT_EQ(tet.shape.faces.size(), 4u);
  EXPECT_EQ(tet.shape.faces[3], (std::vector<int>{1, 2, 3}));
  EXPECT_DOUBLE_EQ(tet.shape.rounding_radius, 0.0005);
  EXPECT_NEAR(tet.orientation.norm(), 1.0, 1e-15);  // normalised exactly
  EXPECT_NEAR(tet.orientation.w(), std::sqrt(0.5), 1e-7);
  EXPECT_NEAR(tet.orientation.z(), std::sqrt(0.5), 1e-7);
  EXPECT_EQ(tet.angular_velocity, Vec3(0, 5, 0));
  EXPECT_EQ(spec.scene.bodies[1].shape.kind, ShapeSpec::Kind::shell_sector);
  EXPECT_EQ(spec.seed, 7u);

  ASSERT_EQ(spec.scene.walls.size(), 2u);
  EXPECT_EQ(spec.scene.walls[0].kind, WallSpec::Kind::plane);
  EXPECT_EQ(spec.scene.walls[0].normal, Vec3(0, 0, 1));
  const WallSpec& mould = spec.scene.walls[1];
  EXPECT_EQ(mould.name, "mould");
  EXPECT_EQ(mould.kind, WallSpec::Kind::cylinder);
  EXPECT_EQ(mould.axis, Vec3(0, 0, 1));
  EXPECT_DOUBLE_EQ(mould.radius, 0.03);
  EXPECT_DOUBLE_EQ(spec.contact.wall_friction, 0.08);
  EXPECT_DOUBLE_EQ(spec.output.snapshot_every, 0.01);
}

TEST(SpecParse, BoxAndSphereShapes) {
  const RunSpec box = parse_spec(read_file(kExamples / "scene_box_on_plane.json"));
  ASSERT_EQ(box.scene.bodies.size(), 1u);
  EXPECT_EQ(box.scene.bodies[0].shape.kind, ShapeSpec::Kind::box);
  EXPECT_EQ(box.scene.bodies[0].shape.size, Vec3(0.02, 0.01, 0.005));
  EXPECT_EQ(box.time.dt, 1e-6);

  const RunSpec spheres = parse_spec(read_file(kExamples / "scene_two_spheres.json"));
  ASSERT_EQ(spheres.scene.bodies.size(), 2u);
  EXPECT_EQ(spheres.scene.bodies[1].shape.kind, ShapeSpec::Kind::sphere);
  EXPECT_DOUBLE_EQ(spheres.scene.bodies[1].shape.radius, 0.005);
  EXPECT_EQ(spheres.scene.bodies[1].velocity, Vec3(-0.5, 0, 0));
  EXPECT_EQ(spheres.scene.gravity, Vec3::Zero());
}

// --- errors at their exact pointers ---------------------------------------------

TEST(SpecParse, NonPositiveStiffness) {
  for (double kn : {-1.0, 0.0}) {
    json doc = minimal();
    doc["contact"] = {{"kn", kn}};
    const auto e = error_of(doc);
    EXPECT_ISSUE(e, "/contact/kn", "must be > 0");
    ASSERT_TRUE(e);
    EXPECT_FALSE(e->syntax());
    EXPECT_EQ(e->issues().size(), 1u) << dump(e);  // no parent summaries
  }
}

TEST(SpecParse, ZeroTimeStep) {
  json doc = minimal();
  doc["time"] = {{"dt", 0}};
  EXPECT_ISSUE(error_of(doc), "/time/dt", "must be > 0");
}

TEST(SpecParse, ZeroRadius) {
  json doc = minimal();
  doc["bodies"] = {sphere_body(0)};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/bodies/0/shape/sphere/radius", "must be > 0");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
}

TEST(SpecParse, NonUnitQuaternion) {
  json doc = minimal();
  doc["bodies"] = {sphere_body(), sphere_body()};
  doc["bodies"][1]["orientation"] = {1, 0, 0, 0.01};
  EXPECT_ISSUE(error_of(doc), "/bodies/1/orientation", "unit quaternion");
  doc["bodies"][1]["orientation"] = {0, 0, 0, 0};
  EXPECT_ISSUE(error_of(doc), "/bodies/1/orientation", "zero");
  // Within 1e-6 of unit length is accepted (and normalised).
  doc["bodies"][1]["orientation"] = {0.7071068, 0.7071068, 0, 0};
  EXPECT_NEAR(parse_spec(doc).scene.bodies[1].orientation.norm(), 1.0, 1e-15);
}

TEST(SpecParse, UnknownKeysAreNamedAtTheirPointer) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["foo"] = 1;
  doc["bodies"][0]["bar"] = 2;  // valijson names only one: both are reported
  doc["gravty"] = {0, 0, -9.81};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/bodies/0/foo", "unknown key 'foo'");
  EXPECT_ISSUE(e, "/bodies/0/bar", "unknown key 'bar'");
  EXPECT_ISSUE(e, "/gravty", "unknown key 'gravty'");
  EXPECT_ISSUE(e, "/gravty", "gravity");  // the allowed keys are listed
}

TEST(SpecParse, PointerTokensAreEscaped) {
  json doc = minimal();
  doc["contact"] = {{"a/b~c", 1}};
  EXPECT_ISSUE(error_of(doc), "/contact/a~1b~0c", "unknown key 'a/b~c'");
}

TEST(SpecParse, DuplicateWallName) {
  json doc = minimal();
  doc["walls"] = {floor_wall("floor"), floor_wall("top"), floor_wall("floor")};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/walls/2/name", "duplicate wall name 'floor'");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
}

TEST(SpecParse, BadWallName) {
  json doc = minimal();
  doc["walls"] = {floor_wall("Floor")};
  EXPECT_ISSUE(error_of(doc), "/walls/0/name", "pattern");
}

TEST(SpecParse, WallNeedsExactlyOneGeometry) {
  json doc = minimal();
  doc["walls"] = {{{"name", "w"}}};
  EXPECT_ISSUE(error_of(doc), "/walls/0", "must have exactly one of plane, cylinder (found none)");
  doc["walls"][0]["plane"] = floor_wall()["plane"];
  doc["walls"][0]["cylinder"] = {{"axis_point", {0, 0, 0}}, {"axis", {0, 0, 1}}, {"radius", 1}};
  EXPECT_ISSUE(error_of(doc), "/walls/0", "found plane, cylinder");
}

TEST(SpecParse, WallNormalAndAxisMustBeUnit) {
  json doc = minimal();
  doc["walls"] = {floor_wall("floor"),
                  {{"name", "mould"},
                   {"cylinder", {{"axis_point", {0, 0, 0}}, {"axis", {0, 0, 2}}, {"radius", 0.1}}}}};
  doc["walls"][0]["plane"]["normal"] = {0, 0, 0};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/walls/0/plane/normal", "zero-length");
  EXPECT_ISSUE(e, "/walls/1/cylinder/axis", "unit vector");
}

TEST(SpecParse, Kind) {
  EXPECT_ISSUE(error_of(json{{"duration", 1}}), "/kind", "required key 'kind' is missing");
  const auto unknown = error_of(json{{"kind", "avalanche"}});
  EXPECT_ISSUE(unknown, "/kind", "unknown kind 'avalanche'");
  EXPECT_ISSUE(unknown, "/kind", "scene");  // names the known kinds
  EXPECT_ISSUE(error_of(json{{"kind", 3}}), "/kind", "must be a string");
  // Every kind of DESIGN.md section 4 is available: the kind alone is a complete spec.
  for (const char* kind : {"deposition", "oedometer", "radial"}) {
    EXPECT_NO_THROW(parse_spec(json{{"kind", kind}})) << kind;
  }
  EXPECT_ISSUE(error_of(std::string("[1, 2]")), "", "JSON object");
}

TEST(SpecParse, MissingOrMistypedPosition) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0].erase("position");
  EXPECT_ISSUE(error_of(doc), "/bodies/0/position", "required key 'position' is missing");
  doc["bodies"][0]["position"] = "x";
  EXPECT_ISSUE(error_of(doc), "/bodies/0/position", "must be an array of 3 numbers");
  doc["bodies"][0]["position"] = {1, 2};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/position", "must be an array of 3 numbers (has 2)");
  doc["bodies"][0]["position"] = {1, 2, "z"};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/position/2", "must be a number");
}

TEST(SpecParse, MissingDuration) {
  EXPECT_ISSUE(error_of(json{{"kind", "scene"}}), "/duration", "required key 'duration'");
}

TEST(SpecParse, MalformedJson) {
  const auto e = error_of(std::string("{\"kind\": \"scene\",\n  \"duration\": }"));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->syntax());
  ASSERT_EQ(e->issues().size(), 1u);
  EXPECT_EQ(e->issues()[0].pointer, "");
  EXPECT_NE(e->issues()[0].message.find("line 2"), std::string::npos) << e->what();
  EXPECT_NE(e->issues()[0].message.find("column"), std::string::npos) << e->what();
  EXPECT_TRUE(error_of(std::string(""))->syntax());
}

TEST(SpecParse, TrailingTextIsMalformed) {
  const auto e = error_of(std::string(R"({"kind": "scene", "duration": 1} x)"));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->syntax());
}

TEST(SpecParse, InvalidUtf8GivesSerialisableIssues) {
  const auto e = error_of(std::string("{\"kind\": \"scene\", \"name\": \"\xff\"}"));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->syntax());
  EXPECT_NO_THROW(issues_to_json(e->issues()).dump()) << e->what();

  json doc = minimal();  // built in C++: nlohmann does not check UTF-8 here
  doc["contact"] = {{"k\xff", 1}};
  std::optional<SpecError> built;
  try {
    parse_spec(doc);
  } catch (const SpecError& err) {
    built = err;
  }
  ASSERT_TRUE(built);
  EXPECT_NO_THROW(issues_to_json(built->issues()).dump()) << built->what();
}

TEST(SpecParse, IntegerBeyondInt64) {
  const auto e = error_of(std::string(R"({"kind": "scene", "duration": 1, "seed": 18446744073709551615})"));
  EXPECT_ISSUE(e, "/seed", "too large");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  EXPECT_EQ(parse_spec(std::string(R"({"kind": "scene", "duration": 1, "seed": 9223372036854775807})")).seed,
            9223372036854775807u);
}

TEST(SpecParse, NonFiniteNumbers) {
  // nlohmann parses an overflowing literal as inf.
  const auto e = error_of(std::string(
      R"({"kind": "scene", "duration": 1e999, "contact": {"kn": -1e999}, "gravity": [0, 0, 1e999]})"));
  EXPECT_ISSUE(e, "/duration", "finite");
  EXPECT_ISSUE(e, "/contact/kn", "finite");
  EXPECT_ISSUE(e, "/gravity/2", "finite");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 3u) << dump(e);  // no "must be > 0" on top of -inf

  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["orientation"] = {std::nan(""), 0, 0, 0};  // possible from C++
  EXPECT_ISSUE(error_of(doc.dump()), "/bodies/0/orientation/0", "");  // dump() writes null
  const auto direct = [&] {
    try {
      parse_spec(doc);
    } catch (const SpecError& err) {
      return std::optional<SpecError>(err);
    }
    return std::optional<SpecError>();
  }();
  EXPECT_ISSUE(direct, "/bodies/0/orientation/0", "finite");
}

TEST(SpecParse, ShapeNeedsExactlyOneKind) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["shape"] = json::object();
  const std::string words = "must have exactly one of sphere, box, shell_sector, polyhedron";
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape", words);
  doc["bodies"][0]["shape"] = {{"sphere", {{"radius", 1}}}, {"shell_sector", json::object()}};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape", words);
  doc["bodies"][0]["shape"] = {{"cube", {{"edge", 1}}}};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/bodies/0/shape/cube", "unknown key 'cube'");
  EXPECT_ISSUE(e, "/bodies/0/shape", words);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 2u) << dump(e);  // not one per oneOf branch
}

TEST(SpecParse, ShellSectorTakesNoKeys) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["shape"] = {{"shell_sector", {{"sectors", 6}}}};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/shell_sector/sectors", "unknown key");
}

TEST(SpecParse, BoxRoundingTooLarge) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["shape"] = {{"box", {{"size", {0.02, 0.01, 0.004}}, {"rounding_radius", 0.002}}}};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/box/rounding_radius", "half the smallest size");
  doc["bodies"][0]["shape"]["box"]["size"] = {0.02, 0, 0.004};
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/box/size/1", "must be > 0");
  doc["bodies"][0]["shape"]["box"].erase("rounding_radius");
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/box/rounding_radius", "is missing");
}

json tetrahedron() {
  return {{"vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
          {"faces", {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}},
          {"rounding_radius", 0.1}};
}

TEST(SpecParse, PolyhedronFaceIndexOutOfRange) {
  json doc = minimal();
  doc["bodies"] = {sphere_body()};
  doc["bodies"][0]["shape"] = {{"polyhedron", tetrahedron()}};
  EXPECT_NO_THROW(parse_spec(doc));
  doc["bodies"][0]["shape"]["polyhedron"]["faces"][3][2] = 4;
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/polyhedron/faces/3/2", "out of range");
  doc["bodies"][0]["shape"]["polyhedron"]["faces"][3][2] = -1;
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/polyhedron/faces/3/2", "must be >= 0");
  doc["bodies"][0]["shape"]["polyhedron"]["vertices"].erase(3);
  EXPECT_ISSUE(error_of(doc), "/bodies/0/shape/polyhedron/vertices", "at least 4");
}

TEST(SpecParse, ImpossibleShellGeometry) {
  json doc = minimal();
  doc["shell"] = {{"inner_radius", 0.009}};
  EXPECT_ISSUE(error_of(doc), "/shell/inner_radius", "less than outer_radius");
  doc["shell"] = {{"rounding_radius", 0.0013}};  // wall 2.4 mm thick
  EXPECT_ISSUE(error_of(doc), "/shell/rounding_radius", "wall thickness");
  doc["shell"] = {{"length", 0.001}};
  EXPECT_ISSUE(error_of(doc), "/shell/length", "greater than 2 * rounding_radius");
  doc["shell"] = {{"sectors", 2}};
  EXPECT_ISSUE(error_of(doc), "/shell/sectors", "must be >= 3");
  doc["shell"] = {{"sectors", 12.5}};
  EXPECT_ISSUE(error_of(doc), "/shell/sectors", "must be an integer");
}

TEST(SpecParse, RangesOfTopLevelSettings) {
  json doc = minimal();
  doc["threads"] = 0;
  doc["seed"] = -1;
  doc["duration"] = 0;
  doc["time"] = {{"numerical_damping", 1}};
  doc["contact"] = {{"normal_damping", 1.5}, {"friction", -0.1}};
  doc["output"] = {{"history_every", -1}};
  doc["name"] = 5;
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/threads", "must be >= 1");
  EXPECT_ISSUE(e, "/seed", "must be >= 0");
  EXPECT_ISSUE(e, "/duration", "must be > 0");
  EXPECT_ISSUE(e, "/time/numerical_damping", "must be < 1");
  EXPECT_ISSUE(e, "/contact/normal_damping", "must be <= 1");
  EXPECT_ISSUE(e, "/contact/friction", "must be >= 0");
  EXPECT_ISSUE(e, "/output/history_every", "must be >= 0");
  EXPECT_ISSUE(e, "/name", "must be a string");
}

TEST(SpecParse, SeveralErrorsAreAllReported) {
  json doc = {{"kind", "scene"}, {"contact", {{"kn", -1}}}, {"colour", "red"}};
  doc["bodies"] = {sphere_body(), sphere_body(0)};
  doc["bodies"][0]["orientation"] = {2, 0, 0, 0};
  doc["bodies"][1].erase("position");
  doc["walls"] = {floor_wall(), floor_wall()};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/duration", "required key 'duration' is missing");
  EXPECT_ISSUE(e, "/contact/kn", "must be > 0");
  EXPECT_ISSUE(e, "/colour", "unknown key 'colour'");
  EXPECT_ISSUE(e, "/bodies/0/orientation", "unit quaternion");
  EXPECT_ISSUE(e, "/bodies/1/shape/sphere/radius", "must be > 0");
  EXPECT_ISSUE(e, "/bodies/1/position", "is missing");
  EXPECT_ISSUE(e, "/walls/1/name", "duplicate");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 7u) << dump(e);
  // what() lists them all, one per line.
  EXPECT_NE(std::string(e->what()).find("/walls/1/name: duplicate"), std::string::npos);
  // Sorted by pointer, array indices numerically.
  EXPECT_EQ(e->issues().front().pointer, "/bodies/0/orientation");
  const json errors = issues_to_json(e->issues());
  ASSERT_EQ(errors.size(), 7u);
  EXPECT_EQ(errors[0]["pointer"], "/bodies/0/orientation");
  EXPECT_TRUE(errors[0]["message"].is_string());
}

TEST(SpecParse, IssuesAreSortedWithNumericIndices) {
  json doc = minimal();
  doc["bodies"] = json::array();
  for (int i = 0; i < 12; ++i) doc["bodies"].push_back(sphere_body(i == 2 || i == 10 ? 0 : 1));
  const auto e = error_of(doc);
  ASSERT_TRUE(e);
  ASSERT_EQ(e->issues().size(), 2u) << dump(e);
  EXPECT_EQ(e->issues()[0].pointer, "/bodies/2/shape/sphere/radius");
  EXPECT_EQ(e->issues()[1].pointer, "/bodies/10/shape/sphere/radius");
}

// A document nested a million levels deep (1 MB: under the server's body limit)
// overflowed the stack in the recursive checks and killed the process (issue 17,
// found while writing the fuzz harness). Now it is one issue, as text and as a
// document built elsewhere, and a spec's own depth (6) is far from the bound.
TEST(SpecParse, DeepNestingIsAnIssueNotACrash) {
  const std::size_t depth = 1000000;
  const std::string text = R"({"kind": "scene", "duration": 0.1, "x": )" + std::string(depth, '[') +
                           std::string(depth, ']') + "}";
  const auto e = error_of(text);
  EXPECT_ISSUE(e, "", "deeper than 64 levels");
  ASSERT_TRUE(e);
  EXPECT_FALSE(e->syntax());  // JSON all the same: 422, not 400
  json doc = json::parse(text);  // nlohmann parses it without recursion
  try {
    parse_spec(doc);
    ADD_FAILURE() << "no SpecError";
  } catch (const SpecError& err) {
    ASSERT_EQ(err.issues().size(), 1u);
    EXPECT_NE(err.issues()[0].message.find("deeper than 64 levels"), std::string::npos);
  }
  // 60 levels are fine as far as depth goes (the unknown key is the problem).
  const std::string ok = R"({"kind": "scene", "duration": 0.1, "x": )" + std::string(60, '[') + std::string(60, ']') + "}";
  EXPECT_ISSUE(error_of(ok), "/x", "unknown key");
}

}  // namespace
}  // namespace tube
