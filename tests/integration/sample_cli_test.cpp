// The deposition and oedometer runs through the real `dem` binary, on a sample
// small enough for a test (a few shells in a narrow mould): the deposition
// settles without deep overlaps or breaks, its result is a sample the
// oedometer reads back, the compression breaks bonds and raises the stress,
// and the void ratio follows the plate (e = (1 + e0) exp(-eps_a) - 1).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "cli_util.hpp"
#include "io/result_file.hpp"
#include "xdmf_check.hpp"

namespace tube::cli_test {
namespace {

nlohmann::json summary_of(const CliResult& r) {
  for (const auto& rec : ndjson_records(r.out))
    if (rec["type"] == "summary") return rec;
  ADD_FAILURE() << "no summary line\n" << r.describe();
  return {};
}

std::vector<nlohmann::json> history_of(const CliResult& r) {
  std::vector<nlohmann::json> out;
  for (const auto& rec : ndjson_records(r.out))
    if (rec["type"] == "history") out.push_back(rec);
  return out;
}

// Five shells stacked in a narrow mould (5 cm), axes horizontal and at rest at
// the start (a shell standing upright alone between the plates is loaded along
// its rigid sectors: the overlaps grow past r and the run fails, as it must),
// dropped from their grid places (as rigid bodies: the default); the rest
// threshold is raised so the test ends as soon as they lie still (~0.45 s).
const nlohmann::json kDeposition = {
    {"kind", "deposition"},
    {"deposition",
     {{"clusters", 5}, {"mould_diameter", 0.05}, {"initial_speed", 0.0}, {"max_time", 0.8}, {"orientations", "horizontal"},
      {"rest_kinetic_energy", 1e-3}, {"rest_time", 0.005}}},
    {"output", {{"history_every", 0.005}, {"snapshot_every", 0.1}}}};

// result.xdmf passes the independent checker, with a step per snapshot and the
// final state (a run stops between two snapshots).
void expect_xdmf_opens(const fs::path& out, std::size_t snapshots, std::size_t bodies) {
  const xdmf_check::Report r = xdmf_check::check_file(out / "result.xdmf");
  EXPECT_TRUE(r.problems.empty()) << r.describe();
  ASSERT_EQ(r.collections.size(), 3u);  // surface, centres, walls
  for (const auto& c : r.collections) {
    ASSERT_EQ(c.grids.size(), snapshots + 1) << c.name;
    EXPECT_EQ(c.grids.back().group, "/final");
  }
  EXPECT_EQ(r.collections[1].grids[0].points, bodies);
  EXPECT_EQ(r.collections[2].name, "walls");
  // Bottom and top plates as discs of 48 segments (49 points), the mould as a tube
  // of two rings of 48.
  EXPECT_EQ(r.collections[2].grids[0].points, 49u + 96u + 49u);
  EXPECT_EQ(r.collections[2].grids[0].cells, 48u + 96u + 48u);
}

// The walls of every recorded state (result.h5 /walls, issue 17): the bottom
// plate, the mould and the top plate, each drawn where it was: the plates' discs
// in their planes, centred on the mould's axis with 1.1 x its radius; the mould's
// tube from the bottom plate up to the top plate when that closes it.
void expect_walls_drawn(const fs::path& h5, double mould_diameter, bool plate_on_sample) {
  const ResultReader file(h5.string());
  const std::optional<WallTable> t = file.walls();
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->names, (std::vector<std::string>{"bottom", "mould", "top"}));
  EXPECT_EQ(t->kind, (std::vector<std::int8_t>{0, 1, 0}));
  EXPECT_DOUBLE_EQ(t->radius[1], 0.5 * mould_diameter);
  std::vector<Snapshot> states;
  for (int k : file.snapshot_indices()) states.push_back(file.snapshot(k));
  states.push_back(file.final_state());
  for (const Snapshot& s : states) {
    ASSERT_TRUE(s.walls.has_value()) << "t = " << s.time;
    ASSERT_EQ(s.walls->position.size(), 3u);
    ASSERT_EQ(s.walls->mesh_points.size(), 3 * t->point_wall.size());
    const double z_top = s.walls->position[2].z(), z_bottom = s.walls->position[0].z();
    double ring_lo = 1e9, ring_hi = -1e9;
    for (std::size_t p = 0; p < t->point_wall.size(); ++p) {
      const Vec3 x(s.walls->mesh_points[3 * p], s.walls->mesh_points[3 * p + 1], s.walls->mesh_points[3 * p + 2]);
      const double rho = std::hypot(x.x(), x.y());
      if (t->point_wall[p] == 0) {
        EXPECT_NEAR(x.z(), z_bottom, 1e-6);
      } else if (t->point_wall[p] == 2) {
        EXPECT_NEAR(x.z(), z_top, 1e-6 * std::max(1.0, z_top));
      }
      if (t->point_wall[p] != 1 && rho > 1e-9) {
        EXPECT_NEAR(rho, 1.1 * 0.5 * mould_diameter, 1e-6);
      }
      if (t->point_wall[p] == 1) {
        EXPECT_NEAR(rho, 0.5 * mould_diameter, 1e-6);
        ring_lo = std::min(ring_lo, x.z());
        ring_hi = std::max(ring_hi, x.z());
      }
    }
    EXPECT_NEAR(ring_lo, z_bottom, 1e-6);
    EXPECT_LE(ring_hi, z_top + 1e-6 * std::max(1.0, z_top));  // never above the lid
    if (plate_on_sample) {
      EXPECT_NEAR(ring_hi, z_top, 1e-6);  // an oedometer: closed by its top plate
    }
    EXPECT_GT(ring_hi, ring_lo);
  }
  // The upper plate of the last state is where the run left it.
  const Snapshot fin = file.final_state();
  EXPECT_GT(fin.walls->position[2].z(), 0.0);
}

class SampleRuns : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    const fs::path spec = write_spec(*dir_, "deposition.json", kDeposition);
    deposition_ = new CliResult(
        run_dem({"run", spec.string(), "--out", (dir_->path() / "dep").string(), "--threads", "1"}, *dir_));
  }
  static void TearDownTestSuite() {
    delete deposition_;
    delete dir_;
  }
  static TempDir* dir_;
  static CliResult* deposition_;
};
TempDir* SampleRuns::dir_ = nullptr;
CliResult* SampleRuns::deposition_ = nullptr;

// seating_test "window_mean": the seated rest asks the plate stress averaged
// over the rest window (not at every step) to be within 5 % of the target; the
// summary names the test and gives that average. A seated rest passing the
// every-step test passes this one too, so the same sample seats no later.
TEST(SampleSeating, WindowMeanTestSeatsOnTheAveragedStress) {
  TempDir dir;
  nlohmann::json spec = kDeposition;
  spec["deposition"]["seating_test"] = "window_mean";
  const fs::path path = write_spec(dir, "mean.json", spec);
  const CliResult r = run_dem({"run", path.string(), "--out", (dir.path() / "mean").string(), "--threads", "1"}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const nlohmann::json s = summary_of(r);
  EXPECT_TRUE(s["at_rest"].get<bool>()) << s.dump(2);
  EXPECT_EQ(s["seating_test"], "window_mean");
  ASSERT_TRUE(s.contains("plate_stress_window_mean")) << s.dump(2);
  EXPECT_NEAR(s["plate_stress_window_mean"].get<double>(), 1000.0, 50.0);
  EXPECT_GT(s["seating_time"].get<double>(), 0.0);
  // The default test, on the same sample (SampleRuns' run is this spec without the key).
  const fs::path plain = write_spec(dir, "plain.json", kDeposition);
  const CliResult p = run_dem({"run", plain.string(), "--out", (dir.path() / "plain").string(), "--threads", "1"}, dir);
  ASSERT_EQ(p.exit_code, 0) << p.describe();
  const nlohmann::json sp = summary_of(p);
  EXPECT_EQ(sp["seating_test"], "every_step");
  EXPECT_FALSE(sp.contains("plate_stress_window_mean"));
  EXPECT_LE(s["seating_time"].get<double>(), sp["seating_time"].get<double>() + 1e-12);
}

TEST_F(SampleRuns, DepositionSettlesWithoutDeepOverlapsOrBreaks) {
  ASSERT_EQ(deposition_->exit_code, 0) << deposition_->describe();
  const nlohmann::json s = summary_of(*deposition_);
  EXPECT_EQ(s["shells"], 5);
  EXPECT_EQ(s["sectors"], 60);
  EXPECT_EQ(s["broken_interfaces"], 0);
  EXPECT_TRUE(s["at_rest"].get<bool>()) << s.dump(2);
  // Deepest overlap at the recorded rows: well below the rounding radius.
  EXPECT_LT(s["max_overlap_at_rows"].get<double>(), 0.05 * 0.5e-3);
  // Five shells of 17 mm: the packing is one to five shell diameters high,
  // and e, e*, n agree with each other for an intact sample:
  // e = 1 / (n V_s) - 1, e* = 1 / (n pi R_ext^2 L) - 1 (V_s per shell).
  const double h = s["initial_height"].get<double>(), n = s["number_density"].get<double>();
  EXPECT_GT(h, 0.015);  // at least one shell diameter (17 mm, less its flats)
  EXPECT_LT(h, 0.09);
  // h0 is the seated plate's height (deposition.seating_stress, default 1000 Pa):
  // it carries the target stress within 5 %, and it lies on the highest skin
  // point, below it by no more than the deepest overlap.
  EXPECT_EQ(s["height_definition"], "seated plate");
  EXPECT_EQ(s["seating_stress"], 1000.0);
  EXPECT_NEAR(s["plate_stress"].get<double>(), 1000.0, 50.0);
  EXPECT_GT(s["seating_time"].get<double>(), 0.0);
  const double top = s["packing_height"].get<double>();
  EXPECT_GE(top - h, 0.0);
  EXPECT_LE(top - h, s["max_overlap_at_rows"].get<double>());
  EXPECT_DOUBLE_EQ(n, 5 / (M_PI * 0.025 * 0.025 * h));
  const double vs = 12 * 1.48321e-7, env = M_PI * 8.5e-3 * 8.5e-3 * 17e-3;
  EXPECT_NEAR(s["void_ratio"].get<double>(), 1 / (n * vs) - 1, 1e-4 * (1 / (n * vs)));
  EXPECT_NEAR(s["void_ratio_star"].get<double>(), 1 / (n * env) - 1, 1e-4 * (1 / (n * env)));
  // History: the contract columns of a deposition.
  const auto rows = history_of(*deposition_);
  ASSERT_GT(rows.size(), 3u);
  for (const char* c : {"step", "time", "kinetic_energy", "contacts", "bonds_broken_fraction",
                        "clusters_broken_fraction", "fragments", "packing_height",
                        "number_density", "void_ratio", "void_ratio_star", "plate_height",
                        "plate_stress"}) {
    EXPECT_TRUE(rows.back().contains(c)) << c;
  }
  // The plate is parked (no height, no stress) while the shells fall.
  EXPECT_TRUE(rows.front()["plate_height"].is_null());
  EXPECT_EQ(rows.front()["plate_stress"], 0.0);
  EXPECT_DOUBLE_EQ(rows.back()["plate_height"].get<double>(), h);
  EXPECT_EQ(rows.back()["fragments"], 5);
  // The file holds the sample: 60 bodies, 240 bonds all intact.
  const ResultReader file((dir_->path() / "dep" / "result.h5").string());
  EXPECT_EQ(file.root().kind, "deposition");
  EXPECT_EQ(file.bonds().interface.size(), 240u);
  const Snapshot fin = file.final_state();
  ASSERT_TRUE(fin.bond_state.has_value());
  EXPECT_EQ(std::count(fin.bond_state->begin(), fin.bond_state->end(), 1), 240);
  // Five intact shells: five fragments, none broken.
  ASSERT_TRUE(fin.fragment.has_value());
  EXPECT_EQ(*std::max_element(fin.fragment->begin(), fin.fragment->end()), 4);
  EXPECT_EQ(std::count(fin.broken->begin(), fin.broken->end(), 1), 0);
  EXPECT_GT(file.snapshot_indices().size(), 2u);
  expect_xdmf_opens(dir_->path() / "dep", file.snapshot_indices().size(), 60);
  expect_walls_drawn(dir_->path() / "dep" / "result.h5", 0.05, false);
}

TEST_F(SampleRuns, OedometerFromTheDepositedSampleBreaksBondsAndFollowsThePlate) {
  ASSERT_EQ(deposition_->exit_code, 0) << deposition_->describe();
  const nlohmann::json spec = {
      {"kind", "oedometer"},
      {"oedometer",
       {{"sample", {{"file", (dir_->path() / "dep" / "result.h5").string()}}},
        {"plate_velocity", 0.5},
        {"max_strain", 0.3}}},
      {"output", {{"history_every", 2e-4}, {"snapshot_every", 2e-3}}}};
  const fs::path p = write_spec(*dir_, "oedometer.json", spec);
  const CliResult r = run_dem({"run", p.string(), "--out", (dir_->path() / "oed").string(), "--threads", "1"}, *dir_);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const nlohmann::json s = summary_of(r);
  EXPECT_GE(s["final_strain"].get<double>(), 0.3);
  // The strain origin is the deposition's h0: the plate starts where it was
  // seated, on a sample that still carries the seating stress.
  const nlohmann::json dep = summary_of(*deposition_);
  EXPECT_DOUBLE_EQ(s["initial_height"].get<double>(), dep["initial_height"].get<double>());
  EXPECT_DOUBLE_EQ(s["e0"].get<double>(), dep["void_ratio"].get<double>());
  // The bonded ring is in the time-step estimate (bonds read back from the file).
  EXPECT_NEAR(s["omega_bonds"].get<double>(), 8.82e5, 0.01 * 8.82e5);
  EXPECT_GT(s["bonds_broken_fraction"].get<double>(), 0.0);
  // e follows the plate exactly: e = (1 + e0) exp(-eps_a) - 1.
  EXPECT_LT(s["max_deviation_e_hencky"].get<double>(), 1e-9);
  const auto rows = history_of(r);
  ASSERT_GT(rows.size(), 10u);
  const double e0 = s["e0"].get<double>();
  EXPECT_EQ(rows.front()["axial_strain"], 0.0);
  // (The moving plate's normal dashpot adds to the seated springs' force.)
  EXPECT_GT(rows.front()["axial_stress"].get<double>(), 0.5 * dep["plate_stress"].get<double>());
  double peak = 0;
  for (const auto& row : rows) {
    const double eps = row["axial_strain"].get<double>();
    EXPECT_NEAR(row["void_ratio"].get<double>(), (1 + e0) * std::exp(-eps) - 1, 1e-3);
    if (row["axial_stress"].is_number()) peak = std::max(peak, row["axial_stress"].get<double>());
    // e* <= e: the closed hollows of intact shells are not counted as voids.
    EXPECT_LE(row["void_ratio_star"].get<double>(), row["void_ratio"].get<double>() + 1e-12);
  }
  EXPECT_GT(peak, 0.0);  // the plate met the sample and loaded it
  for (const char* c : {"axial_strain", "axial_stress", "bottom_stress", "sample_height",
                        "void_ratio", "void_ratio_star", "inertial_number"}) {
    EXPECT_TRUE(rows.back().contains(c)) << c;
  }
  // Every break is an event and a row of /events/bond_breaks.
  int events = 0;
  for (const auto& rec : ndjson_records(r.out)) events += rec["type"] == "event";
  const ResultReader file((dir_->path() / "oed" / "result.h5").string());
  EXPECT_EQ(static_cast<int>(file.bond_breaks().size()), events);
  EXPECT_GT(events, 0);
  // Broken shells are flagged in the last state, and the XDMF opens.
  const Snapshot fin = file.final_state();
  ASSERT_TRUE(fin.broken.has_value());
  EXPECT_GT(std::count(fin.broken->begin(), fin.broken->end(), 1), 0);
  EXPECT_GT(file.snapshot_indices().size(), 2u);
  expect_xdmf_opens(dir_->path() / "oed", file.snapshot_indices().size(), 60);
  expect_walls_drawn(dir_->path() / "oed" / "result.h5", 0.05, true);
}

TEST(SampleSpecs, BadSamplesAreSpecErrorsWithThePointer) {
  TempDir dir;
  auto oedometer = [&](const nlohmann::json& sample) {
    const fs::path p = write_spec(dir, "bad.json",
                                  {{"kind", "oedometer"}, {"oedometer", {{"sample", sample}}}});
    return run_dem({"run", p.string(), "--out", (dir.path() / "bad").string()}, dir);
  };
  const CliResult missing = oedometer({{"file", (dir.path() / "nope.h5").string()}});
  EXPECT_EQ(missing.exit_code, 3) << missing.describe();
  EXPECT_NE(missing.out.find("/oedometer/sample/file"), std::string::npos) << missing.describe();
  const CliResult run = oedometer({{"run", "abc"}});
  EXPECT_EQ(run.exit_code, 3) << run.describe();
  EXPECT_NE(run.out.find("/oedometer/sample/run"), std::string::npos) << run.describe();
  const CliResult two = oedometer({{"run", "abc"}, {"file", "x"}});
  EXPECT_EQ(two.exit_code, 3) << two.describe();
  EXPECT_NE(two.out.find("/oedometer/sample"), std::string::npos) << two.describe();
  // A preset fixes the sample: clusters as well is ambiguous.
  const fs::path p = write_spec(dir, "preset.json",
                                {{"kind", "deposition"}, {"deposition", {{"preset", 6}, {"clusters", 5}}}});
  const CliResult preset = run_dem({"validate", p.string()}, dir);
  EXPECT_EQ(preset.exit_code, 3);
  EXPECT_NE(preset.out.find("/deposition/clusters"), std::string::npos) << preset.describe();
}

// A deposition stopped at its max_time before it came to rest (at_rest: false) is
// no sample unless the oedometer says it accepts one (issue 17, item 4): `dem
// validate` and `dem run` refuse it with exit 3 at /oedometer/sample/file.
TEST(SampleSpecs, AnUnsettledDepositionIsRefusedUnlessAccepted) {
  TempDir dir;
  nlohmann::json dep = kDeposition;
  dep["deposition"]["max_time"] = 0.02;  // the shells are still falling
  dep["output"] = {{"history_every", 0.01}};
  const fs::path dspec = write_spec(dir, "dep.json", dep);
  const CliResult d = run_dem({"run", dspec.string(), "--out", (dir.path() / "dep").string(), "--threads", "1"}, dir);
  ASSERT_EQ(d.exit_code, 0) << d.describe();
  ASSERT_FALSE(summary_of(d)["at_rest"].get<bool>());
  const std::string file = (dir.path() / "dep" / "result.h5").string();
  const fs::path refused = write_spec(dir, "oed.json", {{"kind", "oedometer"}, {"oedometer", {{"sample", {{"file", file}}}}}});
  const CliResult no = run_dem({"validate", refused.string()}, dir);
  EXPECT_EQ(no.exit_code, 3) << no.describe();
  EXPECT_NE(no.out.find("/oedometer/sample/file"), std::string::npos) << no.describe();
  EXPECT_NE(no.out.find("at_rest: false"), std::string::npos) << no.describe();
  EXPECT_NE(no.out.find("accept_unsettled"), std::string::npos) << no.describe();
  const fs::path accepted = write_spec(
      dir, "oed_ok.json",
      {{"kind", "oedometer"}, {"oedometer", {{"sample", {{"file", file}, {"accept_unsettled", true}}}}}});
  const CliResult yes = run_dem({"validate", accepted.string()}, dir);
  EXPECT_EQ(yes.exit_code, 0) << yes.describe();
  // Only with a sample to load: beside an inline deposition the key is allowed, and
  // two sources are still an error.
  const fs::path both = write_spec(
      dir, "both.json",
      {{"kind", "oedometer"}, {"oedometer", {{"sample", {{"file", file}, {"run", "x"}, {"accept_unsettled", true}}}}}});
  const CliResult two = run_dem({"validate", both.string()}, dir);
  EXPECT_EQ(two.exit_code, 3) << two.describe();
  EXPECT_NE(two.out.find("exactly one of file, run, deposition"), std::string::npos) << two.describe();
}

}  // namespace
}  // namespace tube::cli_test
