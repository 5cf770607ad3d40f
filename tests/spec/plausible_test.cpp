// Plausibility bounds of the run specs (issue 17, item 7): a quantity with a
// physical range refuses a value typed in another unit (8.5 for a shell radius of
// 8.5 mm, 50 for a 50 mm mould, 10 for a plate at 10 mm/s) with the pointer, the
// SI unit and the value it was probably meant to be; the research values still
// pass; and every bound in the schemas is consistent (an annotated unit, a
// quantity, the default inside the range).
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

TEST(SpecPlausible, UnitSlipsAreRefusedWithTheUnitAndTheLikelyValue) {
  const auto e1 = error_of(json{{"kind", "radial"}, {"shell", {{"outer_radius", 8.5}}}});
  EXPECT_ISSUE(e1, "/shell/outer_radius",
               "8.5 m is implausible for a shell radius: SI units, metres; plausible: 1e-07 to 1 m "
               "(did you mean 0.0085, i.e. 8.5 millimetres?)");
  const auto e2 = error_of(json{{"kind", "deposition"}, {"deposition", {{"mould_diameter", 50}}}});
  EXPECT_ISSUE(e2, "/deposition/mould_diameter", "did you mean 0.05, i.e. 50 millimetres?");
  const auto e3 = error_of(json{{"kind", "radial"}, {"radial", {{"plate_velocity", 10}}}});
  EXPECT_ISSUE(e3, "/radial/plate_velocity", "10 m/s is implausible for a plate speed: SI units, metres per second");
  EXPECT_ISSUE(e3, "/radial/plate_velocity", "did you mean 0.01, i.e. 10 mm/s?");
  const auto e4 = error_of(json{{"kind", "oedometer"}, {"oedometer", {{"plate_velocity", 50}}}});
  EXPECT_ISSUE(e4, "/oedometer/plate_velocity", "did you mean 0.05");
  // The inline deposition of an oedometer has the deposition's bounds.
  const auto e5 = error_of(
      json{{"kind", "oedometer"}, {"oedometer", {{"sample", {{"deposition", {{"mould_diameter", 110}}}}}}}});
  EXPECT_ISSUE(e5, "/oedometer/sample/deposition/mould_diameter", "did you mean 0.11");
  // Dimensionless and other units.
  const auto e6 = error_of(json{{"kind", "radial"}, {"contact", {{"friction", 30}}}, {"shell", {{"density", 2}}}});
  EXPECT_ISSUE(e6, "/contact/friction", "30 is implausible for a friction coefficient: a dimensionless number");
  EXPECT_ISSUE(e6, "/contact/friction", "did you mean 0.3, i.e. 30 per cent?");
  EXPECT_ISSUE(e6, "/shell/density", "did you mean 2000, i.e. 2 g/cm^3?");
  // Sign bounds keep their own words: a negative radius is no unit slip.
  const auto e7 = error_of(json{{"kind", "radial"}, {"shell", {{"outer_radius", -0.0085}}}, {"contact", {{"friction", -1}}}});
  EXPECT_ISSUE(e7, "/shell/outer_radius", "must be > 0");
  EXPECT_ISSUE(e7, "/contact/friction", "must be >= 0");
  EXPECT_FALSE(has_issue(e7, "/shell/outer_radius", "implausible")) << dump(e7);
}

TEST(SpecPlausible, ResearchValuesPass) {
  // Other shell sizes (a 2 cm tube, a 1 mm one), strengths, frictions and speeds.
  for (const json& doc : {
           json{{"kind", "radial"},
                {"shell", {{"outer_radius", 0.02}, {"inner_radius", 0.015}, {"length", 0.04}, {"rounding_radius", 1e-3}}}},
           json{{"kind", "radial"},
                {"shell", {{"outer_radius", 1e-3}, {"inner_radius", 7e-4}, {"length", 2e-3}, {"rounding_radius", 5e-5}}}},
           json{{"kind", "radial"}, {"bond", {{"fI", 850}, {"fII", 500}}}, {"radial", {{"plate_velocity", 1.0}}}},
           json{{"kind", "deposition"}, {"deposition", {{"preset", 1}, {"friction", 1.0}}}},
           json{{"kind", "oedometer"}, {"oedometer", {{"plate_velocity", 2.0}, {"friction", 0.9}}}, {"shell", {{"density", 7800}}}},
       }) {
    EXPECT_NO_THROW(parse_spec(doc)) << doc.dump();
  }
}

// Every annotated number: a known unit, a quantity, a non-zero bound, and its
// default inside the range (the defaults must pass their own schema).
TEST(SpecPlausible, EveryBoundIsConsistent) {
  int annotated = 0;
  for (const std::string& kind : run_kinds()) {
    const json schema = json::parse(schema_text(kind));
    std::function<void(const json&, const std::string&)> walk = [&](const json& node, const std::string& at) {
      if (node.is_object()) {
        if (node.contains("x-unit")) {
          ++annotated;
          EXPECT_TRUE(node.contains("x-quantity")) << at;
          EXPECT_EQ(node.value("type", ""), "number") << at;
          const std::string u = node["x-unit"];
          EXPECT_TRUE(u == "m" || u == "m/s" || u == "kg/m^3" || u == "Pa" || u == "N/m" || u == "N" ||
                      u == "s" || u == "-")
              << at << ": " << u;
          EXPECT_TRUE(node.contains("minimum") || node.contains("maximum")) << at;
          if (node.contains("default")) {
            const double d = node["default"];
            if (node.contains("minimum")) {
              EXPECT_GE(d, node["minimum"].get<double>()) << at;
            }
            if (node.contains("maximum")) {
              EXPECT_LE(d, node["maximum"].get<double>()) << at;
            }
          }
          EXPECT_NE(node.value("description", "").find("plausible range"), std::string::npos) << at;
        }
        for (const auto& [k, v] : node.items()) walk(v, at + "/" + k);
      } else if (node.is_array()) {
        for (std::size_t i = 0; i < node.size(); ++i) walk(node[i], at + "/" + std::to_string(i));
      }
    };
    walk(schema, kind);
  }
  EXPECT_GT(annotated, 40);
}

}  // namespace
}  // namespace tube
