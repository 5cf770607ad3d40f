// The radial compression run through the real `dem` binary (paper section 2.2,
// Fig. 4): breakage into 4 parts with the cut planes under the plates, the
// force back to zero after rupture, the records of every break, and the same
// bits with 1 and 2 threads.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>

#include "cli_util.hpp"
#include "io/result_file.hpp"

namespace tube::cli_test {
namespace {

std::vector<nlohmann::json> of_type(const std::vector<nlohmann::json>& recs, const std::string& t) {
  std::vector<nlohmann::json> out;
  for (const auto& r : recs)
    if (r["type"] == t) out.push_back(r);
  return out;
}

TEST(RadialRun, CutPlanesUnderThePlatesGiveFourFragmentsOfThreeSectors) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}});
  const CliResult r = run_dem({"run", spec.string(), "--out", (dir / "out").string(), "--threads", "1"}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const auto recs = ndjson_records(r.out);
  const auto summaries = of_type(recs, "summary");
  ASSERT_EQ(summaries.size(), 1u);
  const nlohmann::json& s = summaries[0];
  EXPECT_EQ(s["fragments"], 4);
  EXPECT_EQ(s["fragment_sizes"], nlohmann::json({3, 3, 3, 3}));
  EXPECT_EQ(s["broken_interfaces"], 4);
  EXPECT_EQ(s["stopped_by"], "unloaded");
  // A brittle ring: the force builds up linearly, then drops to zero.
  const double peak = s["peak_force"].get<double>();
  EXPECT_GT(peak, 50.0);
  EXPECT_LT(peak, 500.0);
  EXPECT_EQ(s["final_plate_force"].get<double>(), 0.0);
  EXPECT_GT(s["initial_stiffness"].get<double>(), 0.0);
  // The peak is reached before the first break (with at most one step of
  // difference), at the displacement where the force-displacement line gets it.
  EXPECT_NEAR(s["displacement_at_peak"].get<double>() * s["initial_stiffness"].get<double>(), peak,
              0.1 * peak);

  // Events: one per broken interface, each with its ratios at failure (Eq. 2.2
  // holds: -fI/fI* + (|fII|/fII*)^2 - 1 >= 0, just).
  const auto events = of_type(recs, "event");
  ASSERT_EQ(events.size(), 4u);
  for (const auto& e : events) {
    EXPECT_EQ(e["event"], "bond_break");
    const double phi = -e["fI_ratio"].get<double>() + std::pow(e["fII_ratio"].get<double>(), 2) - 1;
    EXPECT_GE(phi, 0.0);
    EXPECT_LT(phi, 0.01);
  }

  // result.h5: history columns, the break records, the bonds and their states.
  const ResultReader file((dir / "out" / "result.h5").string());
  EXPECT_EQ(file.root().kind, "radial");
  const auto names = file.history_names();
  for (const char* c : {"step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                        "clusters_broken_fraction", "fragments", "plate_displacement", "plate_force"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), c), names.end()) << c;
  }
  const auto force = file.history_column("plate_force");
  const auto frag = file.history_column("fragments");
  const auto broken = file.history_column("bonds_broken_fraction");
  ASSERT_FALSE(force.empty());
  EXPECT_EQ(frag.front(), 1.0);
  EXPECT_EQ(frag.back(), 4.0);
  EXPECT_DOUBLE_EQ(broken.back(), 16.0 / 48.0);
  EXPECT_EQ(file.history_column("clusters_broken_fraction").back(), 1.0);
  EXPECT_EQ(force.back(), 0.0);
  const auto breaks = file.bond_breaks();
  ASSERT_EQ(breaks.size(), 4u);
  for (const BondBreak& b : breaks) {
    EXPECT_EQ(b.cluster, 0);
    // Neighbouring sectors, and the cut planes of a 4-part break: 3 apart.
    EXPECT_TRUE((b.sector_b - b.sector_a + 12) % 12 == 1 || (b.sector_a - b.sector_b + 12) % 12 == 1);
  }
  std::vector<int> cuts;
  for (const BondBreak& b : breaks) {  // cut k lies between sectors k and k + 1 (mod 12)
    const int lo = std::min(b.sector_a, b.sector_b), hi = std::max(b.sector_a, b.sector_b);
    cuts.push_back(lo == 0 && hi == 11 ? 11 : lo);
  }
  std::sort(cuts.begin(), cuts.end());
  for (size_t k = 1; k < cuts.size(); ++k) EXPECT_EQ(cuts[k] - cuts[k - 1], 3);
  const BondTable bonds = file.bonds();
  EXPECT_EQ(bonds.interface.size(), 48u);
  EXPECT_EQ(bonds.fI_star.front(), 85.0);
  const Snapshot fin = file.final_state();
  ASSERT_TRUE(fin.bond_state.has_value());
  EXPECT_EQ(std::count(fin.bond_state->begin(), fin.bond_state->end(), 0), 16);
  EXPECT_EQ(file.bodies().cluster, std::vector<std::int64_t>(12, 0));
}

TEST(RadialRun, SameBitsWithOneAndTwoThreads) {
  // A faster plate and a displacement limit keep it short; --parallel-min 1
  // makes every loop parallel even for 12 bodies.
  TempDir dir;
  const nlohmann::json spec = {{"kind", "radial"},
                               {"output", {{"history_every", 0}}},
                               {"radial", {{"plate_velocity", 0.2}, {"max_displacement", 0.0006}}}};
  const fs::path p = write_spec(dir, "radial.json", spec);
  // Threads that sleep at barriers instead of spinning: on a loaded machine
  // (ctest -j) spinning threads of 12-body steps fight for the cores.
  setenv("OMP_WAIT_POLICY", "PASSIVE", 1);
  std::vector<std::string> outs;
  for (const char* threads : {"1", "2"}) {
    const CliResult r = run_dem({"run", p.string(), "--out", (dir / threads).string(), "--threads",
                                 threads, "--parallel-min", "1"},
                                dir);
    ASSERT_EQ(r.exit_code, 0) << r.describe();
    std::string lines;
    for (const auto& rec : ndjson_records(r.out))
      if (rec["type"] == "history" || rec["type"] == "event") lines += rec.dump() + "\n";
    outs.push_back(lines);
  }
  EXPECT_GT(outs[0].size(), 1000u);
  EXPECT_TRUE(outs[0] == outs[1]) << "histories differ between 1 and 2 threads";
  const ResultReader a((dir / "1" / "result.h5").string()), b((dir / "2" / "result.h5").string());
  const Snapshot fa = a.final_state(), fb = b.final_state();
  for (size_t k = 0; k < fa.position.size(); ++k) {
    EXPECT_EQ(fa.position[k], fb.position[k]) << k;
    EXPECT_EQ(fa.angular_velocity[k], fb.angular_velocity[k]) << k;
  }
  EXPECT_FALSE(a.bond_breaks().empty());
}

TEST(RadialRun, ValidateReportsTheTimeStepAndRejectsAnUnstableOne) {
  TempDir dir;
  const fs::path ok = write_spec(dir, "ok.json", {{"kind", "radial"}});
  const CliResult r = run_dem({"validate", ok.string()}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("time step"), std::string::npos) << r.err;
  // 3e-6 s is above the bonded ring's limit 2 / 8.8e5 rad/s = 2.3e-6 s.
  const fs::path bad = write_spec(dir, "bad.json", {{"kind", "radial"}, {"time", {{"dt", 3e-6}}}});
  const CliResult b = run_dem({"validate", bad.string()}, dir);
  EXPECT_EQ(b.exit_code, 3) << b.describe();
  EXPECT_NE(b.out.find("/time/dt"), std::string::npos) << b.describe();
}

}  // namespace
}  // namespace tube::cli_test
