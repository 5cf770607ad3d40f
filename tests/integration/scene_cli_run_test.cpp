// `dem run` on scenes as its users see it (DESIGN.md sections 4, 5, 7): the real
// binary is run as a child process on the run_* specs of tests/integration/specs/,
// and its exit code, NDJSON, stderr and result.h5 are checked against the contracts
// and the closed-form physics; failures are loud. Usage and `dem validate`:
// scene_cli_test.cpp. Runs are short and use --threads 1 except where the thread
// count is the point.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "cli_util.hpp"
#include "io/result_file.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace cli_test;

// ============================================================================
// dem run: a successful run.

// A run of `spec` into dir/<out>; asserts exit 0 and returns the result.
CliResult run_ok(const std::filesystem::path& spec, const TempDir& dir, const std::string& out,
                 const std::string& threads = "1") {
  CliResult r = run_dem({"run", spec.string(), "--out", (dir / out).string(), "--threads", threads}, dir);
  EXPECT_EQ(r.exit_code, kOk) << spec << "\n" << r.describe();
  return r;
}

// Two equal spheres (R = 5 mm, rho = 2500) meet head-on at 0.5 m/s each; no gravity,
// friction or damping, so the collision is elastic: they swap velocities and the
// kinetic energy at the end is the energy at the start.
TEST(DemCliRun, HeadOnCollision) {
  TempDir dir;
  const std::filesystem::path spec = test_spec("run_head_on.json");
  const CliResult r = run_ok(spec, dir, "out");
  ASSERT_EQ(r.exit_code, kOk);

  // --- NDJSON on stdout ---
  const std::vector<json> records = ndjson_records(r.out);
  ASSERT_FALSE(records.empty());
  const auto progress = of_type(records, "progress");
  const auto history = of_type(records, "history");
  ASSERT_FALSE(progress.empty()) << r.describe();
  ASSERT_FALSE(history.empty()) << r.describe();
  double last_fraction = -1;
  for (const json& p : progress) {
    const double f = p.at("fraction").get<double>();
    EXPECT_GE(f, last_fraction) << "progress goes backwards: " << p;
    EXPECT_LE(f, 1.0) << p;
    last_fraction = f;
  }
  EXPECT_EQ(last_fraction, 1.0);
  for (const json& h : history)
    for (const std::string& c : kContractColumns) EXPECT_TRUE(h.contains(c)) << "no " << c << " in " << h;
  EXPECT_EQ(of_type(records, "error").size(), 0u);
  ASSERT_EQ(of_type(records, "summary").size(), 1u);
  const json& summary = records.back();
  ASSERT_EQ(summary["type"], "summary") << "the summary is the last line";
  for (const char* k : {"steps", "time", "dt", "dt_critical", "kinetic_energy", "threads"})
    EXPECT_TRUE(summary.contains(k)) << "no " << k << " in " << summary;
  EXPECT_EQ(summary["threads"], 1);
  EXPECT_LE(summary["dt"].get<double>(), summary["dt_critical"].get<double>());
  EXPECT_TRUE(contains(r.err, "time step")) << "stderr reports dt and the estimate\n" << r.err;

  // --- result.h5 ---
  const std::filesystem::path h5 = dir / "out" / "result.h5";
  ASSERT_TRUE(std::filesystem::exists(h5)) << r.describe();
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "result.h5.tmp"));
  const ResultReader reader(h5.string());
  const RootInfo root = reader.root();
  EXPECT_EQ(root.kind, "scene");
  EXPECT_EQ(root.run_id, "local");
  EXPECT_FALSE(root.engine_version.empty());
  EXPECT_EQ(reader.format_version(), kResultFormatVersion);  // the reader checked format too
  // The stored spec is the resolved spec, exactly what `dem validate` prints.
  const CliResult v = run_dem({"validate", spec.string()}, dir);
  ASSERT_EQ(v.exit_code, kOk) << v.describe();
  EXPECT_EQ(root.spec, json::parse(v.out));
  EXPECT_EQ(root.spec["contact"]["kn"], 5.5e6);  // a default, applied

  // History: the contract columns, exactly these (no walls, no driven bodies), all
  // the same length, matching the NDJSON rows.
  EXPECT_EQ(reader.history_names(), kContractColumns);
  const History hist = reader.history();
  ASSERT_EQ(hist.columns.size(), kContractColumns.size());
  const size_t rows = hist.columns[0].size();
  for (const auto& c : hist.columns) EXPECT_EQ(c.size(), rows);
  ASSERT_EQ(rows, history.size()) << "one NDJSON history line per stored row";
  const std::vector<double> step = column(reader, "step"), time = column(reader, "time");
  const std::vector<double> ke = column(reader, "kinetic_energy");
  for (size_t k = 0; k < rows; ++k) {
    EXPECT_EQ(step[k], history[k]["step"].get<double>()) << k;
    EXPECT_EQ(time[k], history[k]["time"].get<double>()) << k;
    EXPECT_EQ(ke[k], history[k]["kinetic_energy"].get<double>()) << k;
    if (k > 0) {
      EXPECT_GT(step[k], step[k - 1]);
    }
  }
  EXPECT_EQ(step.front(), 0);
  EXPECT_EQ(step.back(), summary["steps"].get<double>());
  EXPECT_GE(time.back(), 0.004 * (1 - 1e-9));
  EXPECT_EQ(column(reader, "fragments").back(), 2);
  EXPECT_EQ(column(reader, "bonds_broken_fraction").back(), 0);
  // The spheres did collide: some row saw the contact.
  const std::vector<double> contacts = column(reader, "contacts");
  EXPECT_GT(*std::max_element(contacts.begin(), contacts.end()), 0) << "no contact recorded";

  // Elastic: kinetic energy back to the start within 1e-3 (relative), = 2 (m v^2 / 2).
  const double R = 0.005, rho = 2500, m = rho * 4.0 / 3.0 * std::numbers::pi * R * R * R;
  EXPECT_NEAR(ke.front(), m * 0.25, 1e-12 * m);
  EXPECT_NEAR(ke.back(), ke.front(), 1e-3 * ke.front());

  // Bodies: mass = rho 4/3 pi R^3, volume 4/3 pi R^3.
  const BodyTable bodies = reader.bodies();
  ASSERT_EQ(bodies.mass.size(), 2u);
  for (int b = 0; b < 2; ++b) {
    EXPECT_NEAR(bodies.mass[b], m, 1e-12 * m) << b;
    EXPECT_NEAR(bodies.volume[b], m / rho, 1e-12 * m / rho) << b;
  }

  // Final state: velocities reversed, sphere 0 now moving -x; both back apart.
  ASSERT_TRUE(reader.has_final());
  const Snapshot fin = reader.final_state();
  ASSERT_EQ(fin.position.size(), 2u);
  ASSERT_EQ(fin.velocity.size(), 2u);
  ASSERT_EQ(fin.orientation.size(), 2u);
  ASSERT_EQ(fin.angular_velocity.size(), 2u);
  EXPECT_EQ(fin.step, static_cast<std::int64_t>(step.back()));
  EXPECT_NEAR(fin.velocity[0].x(), -0.5, 5e-4);
  EXPECT_NEAR(fin.velocity[1].x(), 0.5, 5e-4);
  for (int b = 0; b < 2; ++b) {
    EXPECT_NEAR(fin.velocity[b].y(), 0, 1e-12);
    EXPECT_NEAR(fin.velocity[b].z(), 0, 1e-12);
    EXPECT_NEAR(fin.angular_velocity[b].norm(), 0, 1e-9);  // frictionless: no spin
  }
  // They meet at t ~ 2 ms (gap 2 mm, closing at 1 m/s) and, 2 ms later, are back
  // near where they started, no longer touching.
  EXPECT_GT(fin.position[1].x() - fin.position[0].x(), 2 * R);
  EXPECT_NEAR(fin.position[0].x(), -0.006, 1e-4);
  EXPECT_EQ(fin.position[0].x(), -fin.position[1].x()) << "the set-up is mirror-symmetric";
}

// A sphere released touching a floor settles (damped) under gravity. Wall::force is
// the force the bodies exert on the wall, so the floor carries -m g along z.
TEST(DemCliRun, FloorCarriesTheWeight) {
  TempDir dir;
  const CliResult r = run_dem({"run", test_spec("run_rest_on_floor.json").string(), "--out",
                               (dir / "out").string(), "--threads", "1", "--run-id", "r-floor-1"}, dir);
  ASSERT_EQ(r.exit_code, kOk) << r.describe();
  const ResultReader reader((dir / "out" / "result.h5").string());
  EXPECT_EQ(reader.root().run_id, "r-floor-1") << "--run-id is stored in the root attributes";
  const auto names = reader.history_names();
  const std::vector<std::string> expected_walls = {"wall_floor_fx", "wall_floor_fy", "wall_floor_fz"};
  ASSERT_GE(names.size(), 10u);
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.begin() + 7), kContractColumns);
  EXPECT_EQ(std::vector<std::string>(names.begin() + 7, names.end()), expected_walls);

  const double m = reader.bodies().mass.at(0), g = 9.81;
  const std::vector<double> fz = column(reader, "wall_floor_fz");
  ASSERT_FALSE(fz.empty());
  EXPECT_NEAR(fz.back(), -m * g, 1e-3 * m * g) << "force of the sphere on the floor";
  EXPECT_NEAR(column(reader, "wall_floor_fx").back(), 0, 1e-9 * m * g);
  EXPECT_NEAR(column(reader, "wall_floor_fy").back(), 0, 1e-9 * m * g);
  EXPECT_EQ(column(reader, "contacts").back(), 1);
  // At rest, resting on the floor.
  const Snapshot fin = reader.final_state();
  EXPECT_LT(fin.velocity[0].norm(), 1e-5);
  EXPECT_NEAR(fin.position[0].z(), 0.005, 1e-6);
  // The summary's wall force is the last history row's, on stdout too.
  const std::vector<json> records = ndjson_records(r.out);
  ASSERT_FALSE(records.empty());
  const json& summary = records.back();
  ASSERT_EQ(summary["type"], "summary");
  EXPECT_EQ(summary["wall_forces"]["floor"][2].get<double>(), fz.back());
  EXPECT_EQ(of_type(records, "history").back()["wall_floor_fz"].get<double>(), fz.back());
}

// A driven plate (body 1, a box moving down at 0.1 m/s) squeezes a sphere lying on a
// floor. The history has body_1_fx/_fy/_fz, the contact force on the plate: zero
// before contact, upward (+z) once it presses the sphere, and balancing the floor's
// reaction (the sphere's weight and inertia are negligible against it).
// --profile: the log ends with the microseconds per step of each phase, over
// the run's steps; the results are those of the run without it, bit for bit.
TEST(DemCliRun, ProfilePrintsThePhasesAndChangesNoResult) {
  TempDir dir;
  const std::string spec = test_spec("run_rest_on_floor.json").string();
  const CliResult plain = run_dem({"run", spec, "--out", (dir / "plain").string(), "--threads", "1"}, dir);
  const CliResult timed =
      run_dem({"run", spec, "--out", (dir / "timed").string(), "--threads", "1", "--profile"}, dir);
  ASSERT_EQ(plain.exit_code, kOk) << plain.describe();
  ASSERT_EQ(timed.exit_code, kOk) << timed.describe();
  EXPECT_EQ(plain.err.find("profile, us per step"), std::string::npos) << plain.err;
  const auto summary = of_type(ndjson_records(timed.out), "summary");
  ASSERT_EQ(summary.size(), 1u);
  const std::string steps = std::to_string(summary[0].at("steps").get<long long>());
  EXPECT_NE(timed.err.find("profile, us per step over " + steps + " steps: total "), std::string::npos)
      << timed.err;
  for (const char* phase : {"drift", "neighbour list", "contacts", "walls", "bonds", "sums", "kick",
                            "breaks and next dt"})
    EXPECT_NE(timed.err.find(std::string(" ") + phase + " "), std::string::npos) << phase << ": " << timed.err;
  const ResultReader a((dir / "plain" / "result.h5").string()), b((dir / "timed" / "result.h5").string());
  ASSERT_EQ(a.history_names(), b.history_names());
  for (const std::string& name : a.history_names()) EXPECT_EQ(column(a, name), column(b, name)) << name;
  EXPECT_EQ(a.final_state().position, b.final_state().position);
}

TEST(DemCliRun, DrivenPlateReaction) {
  TempDir dir;
  const CliResult r = run_ok(test_spec("run_driven_plate.json"), dir, "out");
  ASSERT_EQ(r.exit_code, kOk);
  const ResultReader reader((dir / "out" / "result.h5").string());
  const auto names = reader.history_names();
  const std::vector<std::string> extra = {"wall_floor_fx", "wall_floor_fy", "wall_floor_fz",
                                          "body_1_fx",     "body_1_fy",     "body_1_fz"};
  ASSERT_EQ(names.size(), kContractColumns.size() + extra.size());
  EXPECT_EQ(std::vector<std::string>(names.begin() + 7, names.end()), extra);
  for (const auto& c : reader.history().columns) EXPECT_EQ(c.size(), reader.history_column("step").size());

  const std::vector<double> time = column(reader, "time");
  const std::vector<double> plate = column(reader, "body_1_fz");
  const std::vector<double> floor = column(reader, "wall_floor_fz");
  ASSERT_EQ(plate.size(), time.size());
  // Gap 0.1 mm closed at 0.1 m/s: contact from t = 1 ms.
  for (size_t k = 0; k < time.size(); ++k)
    if (time[k] < 0.9e-3) {
      EXPECT_EQ(plate[k], 0) << "t = " << time[k];
    }
  EXPECT_GT(plate.back(), 1.0) << "the sphere pushes the plate up";
  EXPECT_LT(floor.back(), -1.0) << "the sphere pushes the floor down";
  EXPECT_NEAR(plate.back(), -floor.back(), 0.05 * plate.back());
  EXPECT_NEAR(column(reader, "body_1_fx").back(), 0, 1e-6 * plate.back());
  EXPECT_NEAR(column(reader, "body_1_fy").back(), 0, 1e-6 * plate.back());

  // Driven: its velocity is imposed, never changed by the contact.
  const Snapshot fin = reader.final_state();
  EXPECT_EQ(fin.velocity[1], Vec3(0, 0, -0.1));
  EXPECT_EQ(fin.angular_velocity[1], Vec3::Zero());
  EXPECT_NEAR(fin.position[1].z(), 0.0121 - 0.1 * fin.time, 1e-12);
}

// /final (position, orientation) and /bodies/shapes (core vertices in the body frame)
// redraw each body where the spec put it: a rotated box and a rotated tetrahedron at
// rest in free space. (The body frame is the principal frame, so /final orientation
// need not equal the spec's orientation; the vertices in the world must.)
TEST(DemCliRun, FinalStateRedrawsTheBodies) {
  TempDir dir;
  const std::filesystem::path spec = test_spec("run_redraw.json");
  const CliResult r = run_ok(spec, dir, "out");
  ASSERT_EQ(r.exit_code, kOk);
  const ResultReader reader((dir / "out" / "result.h5").string());
  const BodyTable bodies = reader.bodies();
  const Snapshot fin = reader.final_state();
  const json doc = json::parse(read_text(spec));
  ASSERT_EQ(bodies.shape.size(), 2u);
  ASSERT_EQ(fin.orientation.size(), 2u);

  // World vertices of body b from the file.
  auto from_file = [&](int b) {
    std::vector<Vec3> w;
    for (const Vec3& v : bodies.shapes.at(bodies.shape[b]).vertices)
      w.push_back(fin.position[b] + fin.orientation[b] * v);
    return w;
  };
  auto quat = [](const json& q) { return Quat(q[0], q[1], q[2], q[3]); };
  auto vec = [](const json& v) { return Vec3(v[0], v[1], v[2]); };
  // Every expected world vertex is one of the file's (and as many).
  auto expect_same_set = [](const std::vector<Vec3>& expected, const std::vector<Vec3>& got, int b) {
    ASSERT_EQ(expected.size(), got.size()) << "body " << b;
    for (const Vec3& e : expected) {
      double best = 1e9;
      for (const Vec3& g : got) best = std::min(best, (g - e).norm());
      EXPECT_LT(best, 1e-9) << "body " << b << ": no vertex at " << e.transpose();
    }
  };

  // Box: centred, core = size - 2 r, edges along the local axes.
  {
    const json& b = doc["bodies"][0];
    const Vec3 half = 0.5 * vec(b["shape"]["box"]["size"]) - Vec3::Constant(0.0005);
    std::vector<Vec3> expected;
    for (int sx : {-1, 1})
      for (int sy : {-1, 1})
        for (int sz : {-1, 1})
          expected.push_back(vec(b["position"]) +
                             quat(b["orientation"]) * Vec3(sx * half.x(), sy * half.y(), sz * half.z()));
    EXPECT_EQ(bodies.shapes.at(bodies.shape[0]).kind, "box");
    expect_same_set(expected, from_file(0), 0);
  }
  // Tetrahedron: its frame is the one its vertices are given in, translated so the
  // centre of mass of the swept shape sits at `position`. Compare shapes relative to
  // their vertex means (the centre of mass itself is the mass-properties tests' job).
  {
    const json& b = doc["bodies"][1];
    std::vector<Vec3> local;
    for (const json& v : b["shape"]["polyhedron"]["vertices"]) local.push_back(vec(v));
    Vec3 mean_local = Vec3::Zero();
    for (const Vec3& v : local) mean_local += v / 4.0;
    std::vector<Vec3> got = from_file(1);
    Vec3 mean_got = Vec3::Zero();
    for (const Vec3& v : got) mean_got += v / 4.0;
    std::vector<Vec3> expected;
    for (const Vec3& v : local) expected.push_back(mean_got + quat(b["orientation"]) * (v - mean_local));
    expect_same_set(expected, got, 1);
    // The centre of mass is inside the core, near the vertex mean.
    EXPECT_LT((mean_got - fin.position[1]).norm(), 0.003);
  }
}

// ============================================================================
// Determinism: 25 spheres and 25 rounded boxes in a mould (floor + cylinder),
// gravity, friction 0.3, damping, fixed pseudo-random velocities, 0.02 s. The
// engine promises the same bits whatever the thread count (world.hpp), so every
// double of /final and /history must be identical across --threads 1 and 2, and
// across two runs with 2 threads.

bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// Counts the doubles that differ between two runs' files (and reports the first few).
int compare_results(const std::filesystem::path& a, const std::filesystem::path& b) {
  const ResultReader ra(a.string()), rb(b.string());
  int differ = 0;
  auto note = [&](bool same, const std::string& what) {
    if (same) return;
    if (++differ <= 5) ADD_FAILURE() << what << " differs between " << a << " and " << b;
  };
  const History ha = ra.history(), hb = rb.history();
  EXPECT_EQ(ha.names, hb.names);
  if (ha.names != hb.names) return 1;
  for (size_t c = 0; c < ha.names.size(); ++c) {
    EXPECT_EQ(ha.columns[c].size(), hb.columns[c].size()) << ha.names[c];
    for (size_t k = 0; k < std::min(ha.columns[c].size(), hb.columns[c].size()); ++k)
      note(same_bits(ha.columns[c][k], hb.columns[c][k]), "/history/" + ha.names[c] + "[" + std::to_string(k) + "]");
  }
  const Snapshot fa = ra.final_state(), fb = rb.final_state();
  EXPECT_EQ(fa.step, fb.step);
  note(same_bits(fa.time, fb.time), "/final time");
  EXPECT_EQ(fa.position.size(), fb.position.size());
  EXPECT_EQ(fa.cluster, fb.cluster);
  for (size_t i = 0; i < std::min(fa.position.size(), fb.position.size()); ++i) {
    // (Appended, not "[" + ...: GCC 12 warns falsely on that form, -Wrestrict.)
    std::string at = "[";
    at += std::to_string(i) + "]";
    for (int k = 0; k < 3; ++k) {
      note(same_bits(fa.position[i][k], fb.position[i][k]), "/final/position" + at);
      note(same_bits(fa.velocity[i][k], fb.velocity[i][k]), "/final/velocity" + at);
      note(same_bits(fa.angular_velocity[i][k], fb.angular_velocity[i][k]), "/final/angular_velocity" + at);
    }
    for (int k = 0; k < 4; ++k)
      note(same_bits(fa.orientation[i].coeffs()[k], fb.orientation[i].coeffs()[k]), "/final/orientation" + at);
  }
  return differ;
}

// The NDJSON history lines of a run's stdout, as text (they carry no timings).
std::vector<std::string> history_lines(const std::string& out) {
  std::vector<std::string> lines;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(R"({"type":"history")", 0) == 0) lines.push_back(line);
  return lines;
}

TEST(DemCliRun, BitIdenticalAcrossThreadCounts) {
  TempDir dir;
  const std::filesystem::path spec = test_spec("run_determinism.json");
  const CliResult one = run_ok(spec, dir, "t1", "1");
  const CliResult two = run_ok(spec, dir, "t2", "2");
  const CliResult again = run_ok(spec, dir, "t2b", "2");
  ASSERT_EQ(one.exit_code, kOk);
  ASSERT_EQ(two.exit_code, kOk);
  ASSERT_EQ(again.exit_code, kOk);
  // --threads took effect.
  EXPECT_EQ(ndjson_records(one.out).back()["threads"], 1);
  EXPECT_EQ(ndjson_records(two.out).back()["threads"], 2);

  // Something happened worth comparing: bodies moved, collided and touched walls.
  {
    const ResultReader r((dir / "t1" / "result.h5").string());
    EXPECT_EQ(r.bodies().mass.size(), 50u);
    const std::vector<double> contacts = column(r, "contacts");
    EXPECT_GT(*std::max_element(contacts.begin(), contacts.end()), 0) << "no contact in the run";
    const std::vector<double> floor = column(r, "wall_floor_fz");
    EXPECT_TRUE(std::any_of(floor.begin(), floor.end(), [](double f) { return f != 0; })) << "floor never hit";
  }

  EXPECT_EQ(compare_results(dir / "t1" / "result.h5", dir / "t2" / "result.h5"), 0) << "1 vs 2 threads";
  EXPECT_EQ(compare_results(dir / "t2" / "result.h5", dir / "t2b" / "result.h5"), 0) << "2 threads, twice";
  EXPECT_EQ(history_lines(one.out), history_lines(two.out)) << "NDJSON history, 1 vs 2 threads";
  EXPECT_EQ(history_lines(two.out), history_lines(again.out)) << "NDJSON history, 2 threads twice";
}

// ============================================================================
// A run that goes wrong fails loudly: a soft sphere (kn = 1 N/m) shot at a wall at
// 1000 m/s sinks deeper than its radius within ~60 steps. Exit 1, the reason on
// stderr and as {"type":"error"} on stdout, and no result file (complete or absent).
TEST(DemCliRun, ExcessiveOverlapFailsLoudly) {
  TempDir dir;
  const std::filesystem::path out = dir / "out";
  const CliResult r = run_dem({"run", test_spec("run_fails_overlap.json").string(), "--out", out.string(),
                               "--threads", "1"}, dir);
  EXPECT_EQ(r.exit_code, kFailed) << r.describe();
  EXPECT_TRUE(contains(r.err, "simulation failed at step")) << r.describe();
  EXPECT_TRUE(contains(r.err, "overlap")) << r.describe();
  EXPECT_TRUE(contains(r.err, "wall 'wall'")) << r.describe();

  const std::vector<json> records = ndjson_records(r.out);
  ASSERT_FALSE(records.empty()) << r.describe();
  const auto errors = of_type(records, "error");
  ASSERT_EQ(errors.size(), 1u) << r.describe();
  EXPECT_EQ(records.back()["type"], "error") << "the error is the last line";
  EXPECT_TRUE(contains(errors[0].value("message", ""), "simulation failed at step")) << errors[0];
  EXPECT_TRUE(contains(errors[0].value("message", ""), "overlap")) << errors[0];
  EXPECT_TRUE(errors[0].contains("where") && errors[0]["where"].contains("step")) << errors[0];
  EXPECT_EQ(of_type(records, "summary").size(), 0u) << "no summary for a failed run";

  EXPECT_FALSE(std::filesystem::exists(out / "result.h5"));
  EXPECT_FALSE(std::filesystem::exists(out / "result.h5.tmp"));
}

// An I/O failure is a failed run too: --out names a regular file, so the output
// directory cannot be created. Exit 1 with the reason on stderr.
//
// Regression test for a fixed bug (engine/scene/cli.cpp, dem_main, the `catch (const std::exception& e)` at
// line 152; contract in engine/scene/cli.hpp: exit 1 = "message on stderr and an
// {"type":"error"} line on stdout"): only physics failures (run.cpp's diagnostics
// check) write the {"type":"error"} line; an I/O error (here std::filesystem's
// "cannot create directories: Not a directory") exits 1 with nothing on stdout, so a
// reader of the NDJSON stream (the server) sees the run end without a reason.
// Proposed fix: in that catch, also write NdjsonSink(std::cout).error(e.what()) when
// the exception is not a RunFailed whose line run_spec already wrote (e.g. have
// run_spec catch non-RunFailed exceptions around its body, write the error line and
// rethrow as RunFailed). The stdout expectation below is kept failing.
TEST(DemCliRun, UnwritableOutputFailsLoudly) {
  TempDir dir;
  std::ofstream(dir / "a_file") << "not a directory\n";
  const CliResult r = run_dem({"run", test_spec("run_head_on.json").string(), "--out",
                               (dir / "a_file").string(), "--threads", "1"}, dir);
  EXPECT_EQ(r.exit_code, kFailed) << r.describe();
  EXPECT_TRUE(contains(r.err, "run failed")) << r.describe();
  const std::vector<json> records = ndjson_records(r.out);
  EXPECT_EQ(of_type(records, "error").size(), 1u) << "expected an {\"type\":\"error\"} line\n" << r.describe();
}

}  // namespace
}  // namespace tube
