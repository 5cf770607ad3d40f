// Calibrating the bond law through the spec (paper Eqs. 2.1, 2.2), the way a lab
// calibrates f_I* and f_II* before a radial test: a glued pair pulled or sheared
// at an imposed speed. Two rounded boxes face to face along x share 4 touching
// vertex pairs (4 bonds); both are driven (body 0 held, body 1 moved at speed v
// in the x-y plane at angle theta to the bond axis), and `dem run` records the
// force on body 1 (body_1_fx, _fy: its bonds' force). Against closed forms: the
// interface stiffness 4 k, the failure at 4 f_I* in pure tension and 4 f_II* in
// pure shear, and the mixed-mode displacement at which Eq. 2.2's phi reaches 0:
//   phi = k s cos(theta) / f_I* + (k s sin(theta) / f_II*)^q - 1 = 0
// (per bond: f_I = -k_I s cos theta in tension, f_II = k_II s sin theta).
#include <gtest/gtest.h>

#include <cmath>

#include "cli_util.hpp"

namespace tube::cli_test {
namespace {

constexpr double kI = 5.5e6, kII = 5.5e6;  // N/m
constexpr double fIs = 85, fIIs = 50;      // N
constexpr double kSpeed = 0.1;             // m/s
constexpr double kDt = 1e-7;               // s
constexpr double kSize = 0.01, kR = 0.001; // box edge and rounding radius (m)

struct Pull {
  double peak = 0;        // largest |force on body 1| before the break (N)
  double stiffness = 0;   // |force| / displacement at a quarter of the peak (N/m)
  double s_break = -1;    // displacement at the break (m)
  nlohmann::json event;   // the bond_break event
  double after = -1;      // |force| on the row after the break (N)
};

Pull pull(double theta) {
  TempDir dir;
  const nlohmann::json box = {{"box", {{"size", {kSize, kSize, kSize}}, {"rounding_radius", kR}}}};
  const double vx = kSpeed * std::cos(theta), vy = kSpeed * std::sin(theta);
  const nlohmann::json spec = {
      {"kind", "scene"},
      {"duration", 4e-4},
      {"gravity", {0, 0, 0}},
      {"contact", {{"kn", 5.5e6}, {"kt", 5.5e6}, {"friction", 0.3}}},
      {"bond", {{"kI", kI}, {"kII", kII}, {"fI", fIs}, {"fII", fIIs}, {"q", 2}}},
      {"time", {{"dt", kDt}, {"numerical_damping", 0}}},
      {"output", {{"history_every", 0}, {"snapshot_every", 0}, {"mesh", false}}},
      {"bodies",
       {{{"shape", box}, {"position", {0, 0, 0}}, {"driven", true}},
        {{"shape", box}, {"position", {kSize, 0, 0}}, {"velocity", {vx, vy, 0}}, {"driven", true}}}},
      {"clusters", {{{"bodies", {0, 1}}}}}};
  const fs::path p = write_spec(dir, "pull.json", spec);
  const CliResult r = run_dem({"run", p.string(), "--out", (dir.path() / "out").string(), "--threads", "1"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  Pull out;
  std::int64_t break_step = -1;
  for (const auto& rec : ndjson_records(r.out)) {
    if (rec["type"] == "event" && rec["event"] == "bond_break") {
      out.event = rec;
      break_step = rec["step"].get<std::int64_t>();
    }
  }
  EXPECT_GE(break_step, 0) << "the interface never broke\n" << r.describe();
  for (const auto& rec : ndjson_records(r.out)) {
    if (rec["type"] != "history") continue;
    const std::int64_t step = rec["step"].get<std::int64_t>();
    const double f = std::hypot(rec["body_1_fx"].get<double>(), rec["body_1_fy"].get<double>(),
                                rec["body_1_fz"].get<double>());
    const double s = kSpeed * rec["time"].get<double>();
    if (break_step >= 0 && step > break_step) {
      if (out.after < 0) out.after = f;
      continue;
    }
    if (step == break_step) out.s_break = s;
    if (f > out.peak) out.peak = f;
    if (out.stiffness == 0 && f >= 0.25 * 4 * fIIs && s > 0) out.stiffness = f / s;
  }
  return out;
}

// One step moves body 1 by v dt: the force is known to 4 k v dt.
constexpr double kForceStep = 4 * kI * kSpeed * kDt;  // 0.22 N

TEST(BondCalibration, PureTensionBreaksAtFourTimesFIStar) {
  const Pull p = pull(0);
  EXPECT_NEAR(p.stiffness, 4 * kI, 1e-3 * 4 * kI);
  EXPECT_NEAR(p.peak, 4 * fIs, kForceStep + 1e-9 * fIs);
  EXPECT_NEAR(p.s_break, fIs / kI, 2 * kSpeed * kDt);
  // Pure tensile failure: f_I / f_I* = -1 and no mode II.
  EXPECT_NEAR(p.event["fI_ratio"].get<double>(), -1, kForceStep / fIs);
  EXPECT_LT(p.event["fII_ratio"].get<double>(), 1e-6);
  EXPECT_EQ(p.after, 0.0);  // the halves part: no force once broken
}

TEST(BondCalibration, PureShearBreaksAtFourTimesFIIStar) {
  const Pull p = pull(M_PI / 2);
  EXPECT_NEAR(p.stiffness, 4 * kII, 1e-3 * 4 * kII);
  // The bond lines tilt by s / 2r as the halves slide: a mode-I tension of
  // k s^2 / (4 r), 0.2 % of f_I* at the break, lowers the shear strength by as much.
  EXPECT_NEAR(p.peak, 4 * fIIs, kForceStep + 0.005 * 4 * fIIs);
  EXPECT_NEAR(p.s_break, fIIs / kII, 2 * kSpeed * kDt + 0.005 * fIIs / kII);
  EXPECT_NEAR(p.event["fII_ratio"].get<double>(), 1, 0.005);
}

TEST(BondCalibration, MixedModeBreaksWhereEquation22ReachesZero) {
  for (const double theta : {M_PI / 6, M_PI / 4, M_PI / 3}) {
    const Pull p = pull(theta);
    // a s^2 + b s - 1 = 0 with a = (k sin / f_II*)^2, b = k cos / f_I*.
    const double a = std::pow(kII * std::sin(theta) / fIIs, 2), b = kI * std::cos(theta) / fIs;
    const double s = (-b + std::sqrt(b * b + 4 * a)) / (2 * a);
    EXPECT_NEAR(p.s_break, s, 2 * kSpeed * kDt + 0.005 * s) << "theta " << theta;
    EXPECT_NEAR(p.peak, 4 * kI * s, kForceStep + 0.005 * 4 * kI * s) << "theta " << theta;
    // The breaking bond is on the yield surface: phi = -f_I/f_I* + (|f_II|/f_II*)^2 - 1 ~ 0.
    const double phi = -p.event["fI_ratio"].get<double>() + std::pow(p.event["fII_ratio"].get<double>(), 2) - 1;
    EXPECT_GE(phi, 0.0) << "theta " << theta;
    EXPECT_LT(phi, 0.01) << "theta " << theta;
  }
}

}  // namespace
}  // namespace tube::cli_test
