// The contract of units (schemas/quantities.json, issue 17 item 6): every history
// column and summary field the engine emits, for every run kind, has its entry
// there; the units written into result.h5 are the contract's; and the oedometer
// reports its Eq. 3.3 columns and its constants (E0, e0, h0) while it runs, from
// the one place the engine computes them.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <set>

#include "cli_util.hpp"
#include "io/result_file.hpp"
#include "quantities.hpp"

namespace tube::cli_test {
namespace {

struct RunOut {
  CliResult cli;
  fs::path out;
};

RunOut run(const TempDir& dir, const std::string& name, const nlohmann::json& spec) {
  const fs::path p = write_spec(dir, name + ".json", spec);
  RunOut r{run_dem({"run", p.string(), "--out", (dir / name).string(), "--threads", "1"}, dir), dir / name};
  EXPECT_EQ(r.cli.exit_code, 0) << r.cli.describe();
  return r;
}

// Every key of every history record and of the summary (and of the summary's
// nested deposition summary) has a contract entry; history columns have a unit.
void expect_in_contract(const RunOut& r, const std::string& what) {
  std::set<std::string> columns;
  int summaries = 0;
  for (const auto& rec : ndjson_records(r.cli.out)) {
    if (rec["type"] == "history") {
      for (const auto& [k, v] : rec.items()) {
        if (k == "type") continue;
        columns.insert(k);
        const Quantity* q = history_quantity(k);
        EXPECT_TRUE(q && q->unit) << what << ": history column '" << k << "' is not in schemas/quantities.json";
      }
    }
    if (rec["type"] == "summary") {
      ++summaries;
      std::function<void(const nlohmann::json&, const std::string&)> check = [&](const nlohmann::json& s,
                                                                                   const std::string& at) {
        for (const auto& [k, v] : s.items()) {
          if (at.empty() && k == "type") continue;
          EXPECT_TRUE(summary_quantity(k)) << what << ": summary field '" << at << k << "' is not in schemas/quantities.json";
          if (k == "deposition" && v.is_object()) check(v, "deposition/");
        }
      };
      check(rec, "");
    }
  }
  EXPECT_EQ(summaries, 1) << what;
  EXPECT_FALSE(columns.empty()) << what;
  // result.h5 carries the contract's unit on every history dataset.
  const ResultReader file((r.out / "result.h5").string());
  const History h = file.history();
  ASSERT_EQ(h.names.size(), h.units.size());
  for (std::size_t k = 0; k < h.names.size(); ++k) {
    EXPECT_EQ(h.units[k], history_unit(h.names[k])) << what << ": " << h.names[k];
    EXPECT_TRUE(columns.count(h.names[k])) << what << ": " << h.names[k];
  }
}

const nlohmann::json kTinyDeposition = {{"clusters", 2}, {"mould_diameter", 0.04}, {"initial_speed", 0.0},
                                        {"max_time", 0.05}, {"orientations", "horizontal"}};

TEST(Units, EveryColumnAndSummaryFieldOfEveryKindIsInTheContract) {
  TempDir dir;
  expect_in_contract(run(dir, "radial", {{"kind", "radial"}, {"radial", {{"max_displacement", 5e-5}}}}), "radial");
  expect_in_contract(run(dir, "deposition", {{"kind", "deposition"}, {"deposition", kTinyDeposition}}), "deposition");
  expect_in_contract(run(dir, "oedometer",
                         {{"kind", "oedometer"},
                          {"oedometer", {{"sample", {{"deposition", kTinyDeposition}}}, {"plate_velocity", 0.5}, {"max_strain", 0.01}}},
                          {"output", {{"history_every", 2e-4}}}}),
                     "oedometer");
  // A scene with a wall and a driven body: the patterns wall_<name>_f* and body_<i>_f*.
  nlohmann::json scene = nlohmann::json::parse(read_text(example_spec("scene_two_spheres.json")));
  scene["walls"] = {{{"name", "floor"}, {"plane", {{"point", {0, 0, -1}}, {"normal", {0, 0, 1}}}}}};
  scene["bodies"][0]["driven"] = true;
  expect_in_contract(run(dir, "scene", scene), "scene");
}

// Eq. 3.3 in one place: the oedometer's columns are e* = (e - (1 - d) E0) /
// (1 + (1 - d) E0) of its own e and d (simulated d, and the paper's d = 2 eps_a)
// with the E0 that its progress records carry from the first one on, which is the
// summary's E0.
TEST(Units, OedometerReportsEq33AndItsConstantsWhileItRuns) {
  TempDir dir;
  const RunOut r = run(dir, "oedometer",
                    {{"kind", "oedometer"},
                     {"oedometer", {{"sample", {{"deposition", kTinyDeposition}}}, {"plate_velocity", 0.5}, {"max_strain", 0.02}}},
                     {"output", {{"history_every", 2e-4}}}});
  const auto records = ndjson_records(r.cli.out);
  const auto progress = of_type(records, "progress");
  const auto summary = of_type(records, "summary");
  ASSERT_FALSE(progress.empty());
  ASSERT_EQ(summary.size(), 1u);
  const double E0 = summary[0]["E0"].get<double>();
  EXPECT_GT(E0, 1.1);  // the sectors' rounded solid, not R_int^2 / (R_ext^2 - R_int^2) = 1.062
  EXPECT_LT(E0, 1.25);
  // A progress record with the constants comes at once, after the first row.
  ASSERT_GE(records.size(), 3u);
  EXPECT_EQ(records[0]["type"], "history");
  EXPECT_EQ(records[1]["type"], "progress") << records[1];
  for (const auto& p : progress) {
    ASSERT_TRUE(p.contains("constants")) << p;
    EXPECT_EQ(p["constants"]["E0"].get<double>(), E0);
    EXPECT_EQ(p["constants"]["e0"].get<double>(), summary[0]["e0"].get<double>());
    EXPECT_EQ(p["constants"]["initial_height"].get<double>(), summary[0]["initial_height"].get<double>());
  }
  int rows = 0;
  for (const auto& h : of_type(records, "history")) {
    const double e = h["void_ratio"], d = h["clusters_broken_fraction"], eps = h["axial_strain"];
    auto eq33 = [&](double dd) { return (e - (1 - dd) * E0) / (1 + (1 - dd) * E0); };
    EXPECT_NEAR(h["void_ratio_star_eq33"].get<double>(), eq33(d), 1e-12);
    EXPECT_NEAR(h["void_ratio_star_eq33_paper_d"].get<double>(), eq33(std::min(1.0, 2 * eps)), 1e-12);
    ++rows;
  }
  EXPECT_GT(rows, 5);
}

}  // namespace
}  // namespace tube::cli_test
