// Bonded shells and clusters in a scene spec, and the shell geometry checks
// (schemas/scene.schema.json, defs.schema.json `shell`, engine/spec/):
// the structs are filled, every bad value is reported at its exact pointer, and
// no shell geometry the spec accepts makes make_shell_sector throw.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "geometry/shape.hpp"
#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

json scene() { return {{"kind", "scene"}, {"duration", 0.01}}; }

json sphere_at(double x, bool driven = false) {
  json b = {{"shape", {{"sphere", {{"radius", 0.001}}}}}, {"position", {x, 0, 0}}};
  if (driven) b["driven"] = true;
  return b;
}

// A scene of n spheres of radius 1 mm in a row, touching.
json spheres(int n) {
  json doc = scene();
  doc["bodies"] = json::array();
  for (int i = 0; i < n; ++i) doc["bodies"].push_back(sphere_at(0.002 * i));
  return doc;
}

json shell(const json& geometry) {
  json doc = scene();
  doc["shell"] = geometry;
  return doc;
}

// --- shells and clusters ------------------------------------------------------------

TEST(SpecShells, ShellsAndClustersFillTheStructs) {
  json doc = spheres(5);
  doc["clusters"] = {{{"bodies", {0, 1}}}, {{"bodies", {4, 2, 3}}}};
  doc["shells"] = {{{"position", {0, 0, 0.05}},
                    {"orientation", {0.7071068, 0.7071068, 0, 0}},
                    {"velocity", {0, 0, -1}},
                    {"angular_velocity", {0, 3, 0}}},
                   {{"position", {0.1, 0, 0.05}}}};
  const RunSpec spec = parse_spec(doc);

  ASSERT_EQ(spec.scene.clusters.size(), 2u);
  EXPECT_EQ(spec.scene.clusters[0].bodies, (std::vector<int>{0, 1}));
  EXPECT_EQ(spec.scene.clusters[1].bodies, (std::vector<int>{4, 2, 3}));  // order kept

  ASSERT_EQ(spec.scene.shells.size(), 2u);
  const ShellSpec& a = spec.scene.shells[0];
  EXPECT_EQ(a.position, Vec3(0, 0, 0.05));
  EXPECT_NEAR(a.orientation.norm(), 1.0, 1e-15);  // normalised exactly
  EXPECT_NEAR(a.orientation.w(), std::sqrt(0.5), 1e-7);
  EXPECT_NEAR(a.orientation.x(), std::sqrt(0.5), 1e-7);
  EXPECT_EQ(a.velocity, Vec3(0, 0, -1));
  EXPECT_EQ(a.angular_velocity, Vec3(0, 3, 0));

  // Defaults, written out in `resolved` and equal to the struct's.
  const ShellSpec def;
  const ShellSpec& b = spec.scene.shells[1];
  EXPECT_EQ(b.position, Vec3(0.1, 0, 0.05));
  EXPECT_EQ(b.orientation.coeffs(), def.orientation.coeffs());
  EXPECT_EQ(b.velocity, def.velocity);
  EXPECT_EQ(b.angular_velocity, def.angular_velocity);
  const json& rb = spec.resolved["shells"][1];
  EXPECT_EQ(rb["orientation"], json({1, 0, 0, 0}));
  EXPECT_EQ(rb["velocity"], json({0, 0, 0}));
  EXPECT_EQ(rb["angular_velocity"], json({0, 0, 0}));

  EXPECT_EQ(spec.scene.bodies.size(), 5u);  // shell sectors are not in /bodies
}

TEST(SpecShells, AbsentMeansNone) {
  const RunSpec spec = parse_spec(scene());
  EXPECT_EQ(spec.resolved["clusters"], json::array());
  EXPECT_EQ(spec.resolved["shells"], json::array());
  EXPECT_TRUE(spec.scene.clusters.empty());
  EXPECT_TRUE(spec.scene.shells.empty());
}

TEST(SpecShells, ClusterIndexOutOfRange) {
  json doc = spheres(3);
  doc["clusters"] = {{{"bodies", {0, 3}}}};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/clusters/0/bodies/1",
               "body index 3 is out of range: /bodies has 3 bodies (0..2)");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  // The sectors of /shells do not count: they are bonded already.
  doc["shells"] = {{{"position", {0, 0, 1}}}};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bodies/1", "out of range");
  // No bodies at all.
  json empty = scene();
  empty["clusters"] = {{{"bodies", {0, 1}}}};
  const auto none = error_of(empty);
  EXPECT_ISSUE(none, "/clusters/0/bodies/0", "/bodies has 0 bodies");
  EXPECT_ISSUE(none, "/clusters/0/bodies/1", "/bodies has 0 bodies");
}

TEST(SpecShells, BodyInTwoClusters) {
  json doc = spheres(4);
  doc["clusters"] = {{{"bodies", {0, 1}}}, {{"bodies", {2, 3}}}, {{"bodies", {3, 1}}}};
  const auto e = error_of(doc);
  // Reported at the later listings, naming the first.
  EXPECT_ISSUE(e, "/clusters/2/bodies/0", "body 3 is already in a cluster (/clusters/1/bodies/1)");
  EXPECT_ISSUE(e, "/clusters/2/bodies/1", "body 1 is already in a cluster (/clusters/0/bodies/1)");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 2u) << dump(e);
}

TEST(SpecShells, BodyTwiceInOneCluster) {
  json doc = spheres(3);
  doc["clusters"] = {{{"bodies", {0, 1, 0}}}};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/clusters/0/bodies/2", "repeats item 0");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);  // not also "in two clusters"
}

TEST(SpecShells, DrivenBodyMayBeInACluster) {
  json doc = spheres(3);
  doc["bodies"][2]["driven"] = true;
  doc["clusters"] = {{{"bodies", {1, 2}}}};
  // A pull test of a glued pair (tests/integration/bond_calibration_cli_test.cpp).
  const RunSpec spec = parse_spec(doc.dump());
  ASSERT_EQ(spec.scene.clusters.size(), 1u);
  EXPECT_TRUE(spec.scene.bodies[2].driven);
}

TEST(SpecShells, ClusterShape) {
  json doc = spheres(3);
  doc["clusters"] = {{{"bodies", {1}}}};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bodies", "at least 2");
  doc["clusters"] = {{{"bodies", {-1, 1}}}};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bodies/0", "must be >= 0");
  doc["clusters"] = {{{"bodies", {0, 1.5}}}};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bodies/1", "must be a non-negative integer (got 1.5)");
  doc["clusters"] = {json::object()};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bodies", "required key 'bodies' is missing");
  doc["clusters"] = {{{"bodies", {0, 1}}, {"bond", "strong"}}};
  EXPECT_ISSUE(error_of(doc), "/clusters/0/bond", "unknown key 'bond'");
}

TEST(SpecShells, NonUnitShellOrientation) {
  json doc = scene();
  doc["shells"] = {{{"position", {0, 0, 0}}}, {{"position", {0, 0, 0}}}};
  doc["shells"][0]["orientation"] = {1, 0, 0, 0.01};
  doc["shells"][1]["orientation"] = {0, 0, 0, 0};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/shells/0/orientation", "must be a unit quaternion [w, x, y, z]");
  EXPECT_ISSUE(e, "/shells/1/orientation", "zero-length");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 2u) << dump(e);
}

TEST(SpecShells, ShellNeedsAPositionAndNoOtherKeys) {
  json doc = scene();
  doc["shells"] = {{{"orientation", {1, 0, 0, 0}}, {"radius", 0.01}}};
  const auto e = error_of(doc);
  EXPECT_ISSUE(e, "/shells/0/position", "required key 'position' is missing");
  EXPECT_ISSUE(e, "/shells/0/radius", "unknown key 'radius'");
  doc["shells"] = {{{"position", {0, 0}}}};
  EXPECT_ISSUE(error_of(doc), "/shells/0/position", "must be an array of 3 numbers (has 2)");
}

TEST(SpecShells, OneShellExample) {
  const RunSpec spec = parse_spec(read_file(kExamples / "scene_one_shell.json"));
  ASSERT_EQ(spec.scene.shells.size(), 1u);
  const ShellSpec& s = spec.scene.shells[0];
  EXPECT_EQ(s.position, Vec3(0, 0, 0.0086));
  // +90 degrees about x: the shell axis (local z) lies along world y.
  EXPECT_NEAR(std::abs((s.orientation * Vec3::UnitZ()).y()), 1.0, 1e-15);
  // The lowest point of the skin, R_ext below the axis, clears the floor at z = 0.
  EXPECT_GT(s.position.z() - spec.shell.outer_radius, 0);
  ASSERT_EQ(spec.scene.walls.size(), 1u);
  EXPECT_EQ(spec.scene.walls[0].name, "floor");
}

// --- shell geometry --------------------------------------------------------------

TEST(SpecShellGeometry, TooFewOrTooManySectorsForTheSchema) {
  auto e = error_of(shell({{"sectors", 2}}));
  EXPECT_ISSUE(e, "/shell/sectors", "must be >= 3 (got 2)");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  EXPECT_ISSUE(error_of(shell({{"sectors", 361}})), "/shell/sectors", "must be <= 360");
  EXPECT_NO_THROW(parse_spec(shell({{"sectors", 3}})));
}

TEST(SpecShellGeometry, WallThinnerThanTwiceTheRoundingRadius) {
  // Wall 8.5 - 6.1 = 2.4 mm: r must stay below 1.2 mm.
  for (double r : {1.3e-3, 1.2e-3}) {
    SCOPED_TRACE(r);
    const auto e = error_of(shell({{"rounding_radius", r}}));
    EXPECT_ISSUE(e, "/shell/rounding_radius",
                 "less than half the wall thickness (outer_radius - inner_radius) / 2 = 0.0012 m");
    ASSERT_TRUE(e);
    EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  }
  EXPECT_NO_THROW(parse_spec(shell({{"rounding_radius", 1.19e-3}})));
  EXPECT_ISSUE(error_of(shell({{"inner_radius", 8.5e-3}})), "/shell/inner_radius",
               "less than outer_radius");
}

TEST(SpecShellGeometry, SoManySectorsTheSectorDegenerates) {
  // (R_int + r) sin(pi / N) > r: 6.6 mm x sin(pi / N) > 0.5 mm holds up to N = 41.
  EXPECT_NO_THROW(parse_spec(shell({{"sectors", 41}})));
  const auto e = error_of(shell({{"sectors", 42}}));
  EXPECT_ISSUE(e, "/shell/sectors", "too many sectors");
  EXPECT_ISSUE(e, "/shell/sectors", "0.0004932186177 m <= 0.0005 m");  // 6.6 mm sin(pi / 42)
  EXPECT_ISSUE(e, "/shell/sectors", "at most 41 sectors fit these radii");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  // A small hole and a large rounding radius with the default 12 sectors.
  const auto small = error_of(shell({{"inner_radius", 1e-3}, {"rounding_radius", 1e-3}}));
  EXPECT_ISSUE(small, "/shell/sectors", "at most 5 sectors fit these radii");
  EXPECT_ISSUE(small, "/shell/sectors", "rounding_radius must be below");
}

TEST(SpecShellGeometry, LengthAtMostTwiceTheRoundingRadius) {
  for (double length : {1e-3, 0.9e-3}) {
    SCOPED_TRACE(length);
    const auto e = error_of(shell({{"length", length}}));
    EXPECT_ISSUE(e, "/shell/length", "must be greater than 2 * rounding_radius = 0.001 m");
    ASSERT_TRUE(e);
    EXPECT_EQ(e->issues().size(), 1u) << dump(e);
  }
  EXPECT_NO_THROW(parse_spec(shell({{"length", 1.1e-3}})));
}

TEST(SpecShellGeometry, SeveralProblemsAtOnce) {
  const auto e = error_of(shell({{"rounding_radius", 2e-3}, {"length", 3e-3}, {"density", 0}}));
  EXPECT_ISSUE(e, "/shell/rounding_radius", "wall thickness");
  EXPECT_ISSUE(e, "/shell/length", "greater than 2 * rounding_radius = 0.004 m");
  EXPECT_ISSUE(e, "/shell/density", "must be > 0");
}

// make_shell_sector's own conditions, each just inside and just outside its
// boundary (and far from it): whatever the spec accepts builds, and whatever it
// refuses is named at a parameter's pointer, never only at /shell.
TEST(SpecShellGeometry, AcceptedGeometryAlwaysBuilds) {
  int accepted = 0, refused = 0;
  const double ro = 8.5e-3;
  for (int n : {3, 4, 7, 12, 41, 42, 100, 360}) {
    for (double ri : {1e-4, 1e-3, 6.1e-3, 8.4e-3}) {
      const double s = std::sin(std::numbers::pi / n);
      const double r_sector = ri * s / (1 - s);   // (ri + r) sin(pi / n) = r
      const double r_wall = (ro - ri) / 2;        // ro - ri = 2 r
      for (double r0 : {r_sector, r_wall, 0.5e-3}) {
        for (double f : {1 - 1e-3, 1 - 1e-7, 1 - 1e-12, 1.0, 1 + 1e-12, 1 + 1e-7}) {
          const double r = r0 * f;
          for (double length : {2 * r * (1 + 1e-12), 2 * r * (1 + 1e-5), 17e-3, 1.0}) {
            const json g = {{"outer_radius", ro}, {"inner_radius", ri},
                            {"rounding_radius", r}, {"length", length},
                            {"sectors", n}};
            RunSpec spec;
            try {
              spec = parse_spec(shell(g));
            } catch (const SpecError& e) {
              ++refused;
              for (const SpecIssue& issue : e.issues()) {
                EXPECT_NE(issue.pointer, "/shell") << g.dump() << ": " << e.what();
                EXPECT_EQ(issue.pointer.rfind("/shell/", 0), 0u) << g.dump() << ": " << e.what();
              }
              continue;
            }
            ++accepted;
            EXPECT_NO_THROW(make_shell_sector(spec.shell)) << g.dump();
          }
        }
      }
    }
  }
  EXPECT_GT(accepted, 100);
  EXPECT_GT(refused, 100);
}

}  // namespace
}  // namespace tube
