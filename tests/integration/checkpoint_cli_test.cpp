// Checkpoints through the real `dem` binary: a run killed (SIGKILL) after its
// first checkpoint and resumed with --resume gives the same result.h5 as one
// that ran through, bit for bit; a resume without a checkpoint, or with another
// spec, is refused with a message.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <fstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli_util.hpp"
#include "io/checkpoint_file.hpp"
#include "io/result_file.hpp"

namespace tube::cli_test {
namespace {

// Starts `dem args...` without waiting; stdout and stderr to /dev/null.
pid_t start_dem(const std::vector<std::string>& args, const std::string& stdout_path = "/dev/null") {
  std::vector<std::string> argv_s{dem_binary().string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, stdout_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv_s[0].c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  EXPECT_EQ(rc, 0) << strerror(rc);
  return pid;
}

void expect_same_results(const fs::path& a, const fs::path& b) {
  const ResultReader ra(a.string()), rb(b.string());
  const History ha = ra.history(), hb = rb.history();
  ASSERT_EQ(ha.names, hb.names);
  for (size_t c = 0; c < ha.columns.size(); ++c) {
    ASSERT_EQ(ha.columns[c].size(), hb.columns[c].size()) << ha.names[c];
    for (size_t k = 0; k < ha.columns[c].size(); ++k) {
      const double x = ha.columns[c][k], y = hb.columns[c][k];
      ASSERT_TRUE(x == y || (std::isnan(x) && std::isnan(y)))
          << ha.names[c] << " row " << k << ": " << x << " vs " << y;
    }
  }
  const Snapshot fa = ra.final_state(), fb = rb.final_state();
  ASSERT_EQ(fa.position.size(), fb.position.size());
  EXPECT_EQ(fa.step, fb.step);
  for (size_t k = 0; k < fa.position.size(); ++k) {
    EXPECT_EQ(fa.position[k], fb.position[k]) << k;
    EXPECT_EQ(fa.velocity[k], fb.velocity[k]) << k;
    EXPECT_EQ(fa.angular_velocity[k], fb.angular_velocity[k]) << k;
    EXPECT_EQ(fa.orientation[k].coeffs(), fb.orientation[k].coeffs()) << k;
  }
  EXPECT_EQ(fa.bond_state, fb.bond_state);
  const auto ba = ra.bond_breaks(), bb = rb.bond_breaks();
  ASSERT_EQ(ba.size(), bb.size());
  for (size_t k = 0; k < ba.size(); ++k) {
    EXPECT_EQ(ba[k].step, bb[k].step);
    EXPECT_EQ(ba[k].fI_ratio, bb[k].fI_ratio);
  }
  const auto sa = *ra.summary(), sb = *rb.summary();
  for (const char* key : {"peak_force", "displacement_at_peak", "steps", "fragment_sizes"})
    EXPECT_EQ(sa[key], sb[key]) << key;
}

// The reference: SPEC run straight through into DIR/through, one thread, no checkpoint.
void run_through(const TempDir& dir, const fs::path& spec) {
  const CliResult through =
      run_dem({"run", spec.string(), "--out", (dir / "through").string(), "--threads", "1",
               "--checkpoint-every", "0"},
              dir);
  ASSERT_EQ(through.exit_code, 0) << through.describe();
}

// SIGTERM (a job service stopping its children): the run writes a checkpoint at
// once, exits with 128 + 15, and the resumed run gives the bits of one that ran
// through. No periodic checkpoint can be due: --checkpoint-every is an hour.
// Starts `dem run spec --out out` on one thread, stops it with SIGTERM once its
// loop runs (its first progress record is out), so it checkpoints at once.
void stop_at_first_progress(const fs::path& spec, const fs::path& out, const fs::path& ndjson) {
  const pid_t pid = start_dem({"run", spec.string(), "--out", out.string(), "--threads", "1",
                               "--checkpoint-every", "3600"},
                              ndjson.string());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (read_text(ndjson).find("\"type\":\"progress\"") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(pid, SIGTERM);  // checkpoints at once
  int status = 0;
  waitpid(pid, &status, 0);
}

TEST(Checkpoint, TerminatedRunCheckpointsAtOnceAndResumesToTheSameBits) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}});
  ASSERT_NO_FATAL_FAILURE(run_through(dir, spec));

  const fs::path out = dir / "stopped";
  const fs::path ndjson = dir / "stopped.ndjson";
  const pid_t pid = start_dem({"run", spec.string(), "--out", out.string(), "--threads", "1",
                               "--checkpoint-every", "3600"},
                              ndjson.string());
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  ASSERT_FALSE(fs::exists(out / "checkpoint"));
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "the engine died of the signal instead of stopping";
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM);
  ASSERT_TRUE(fs::exists(out / "checkpoint"));
  EXPECT_FALSE(fs::exists(out / "result.h5"));
  // The stream says so (a job service commits the records before it), then the
  // error line with the signal.
  std::ifstream lines(ndjson);
  std::string line, last_two[2];
  while (std::getline(lines, line)) last_two[0] = std::move(last_two[1]), last_two[1] = line;
  EXPECT_EQ(last_two[0].rfind("{\"type\":\"checkpoint\",\"step\":", 0), 0u) << last_two[0];
  EXPECT_NE(last_two[1].find("\"signal\":15"), std::string::npos) << last_two[1];

  const CliResult resumed =
      run_dem({"run", spec.string(), "--out", out.string(), "--threads", "1", "--resume"}, dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  expect_same_results(dir / "through" / "result.h5", out / "result.h5");
}

TEST(Checkpoint, KilledAndResumedRunGivesTheSameBits) {
  TempDir dir;
  // The default radial run: ~265k steps, several seconds; a checkpoint every
  // 0.3 s of wall time.
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}, {"output", {{"history_every", 0}}}});
  ASSERT_NO_FATAL_FAILURE(run_through(dir, spec));

  const fs::path out = dir / "killed";
  const pid_t pid = start_dem({"run", spec.string(), "--out", out.string(), "--threads", "1",
                               "--checkpoint-every", "0.3"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(out / "checkpoint") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(out / "checkpoint")) << "no checkpoint appeared";
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run ended before it could be killed";
  EXPECT_FALSE(fs::exists(out / "result.h5"));  // nothing partial is published

  const CliResult resumed =
      run_dem({"run", spec.string(), "--out", out.string(), "--threads", "1", "--resume"}, dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find("resumed from"), std::string::npos) << resumed.err;
  EXPECT_FALSE(fs::exists(out / "checkpoint"));  // removed once the result is complete
  expect_same_results(dir / "through" / "result.h5", out / "result.h5");
}

TEST(Checkpoint, ResumeIsRefusedWithoutACheckpointOrWithAnotherSpec) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}});
  const CliResult none = run_dem({"run", spec.string(), "--out", (dir / "x").string(), "--resume"}, dir);
  EXPECT_EQ(none.exit_code, 1) << none.describe();
  EXPECT_NE(none.err.find("no checkpoint"), std::string::npos) << none.describe();

  // A checkpoint of one spec, resumed with another.
  const fs::path out = dir / "y";
  const pid_t pid = start_dem({"run", spec.string(), "--out", out.string(), "--threads", "1",
                               "--checkpoint-every", "0.2"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!fs::exists(out / "checkpoint") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(fs::exists(out / "checkpoint"));
  const fs::path other = write_spec(dir, "other.json", {{"kind", "radial"}, {"radial", {{"plate_velocity", 0.02}}}});
  const CliResult wrong = run_dem({"run", other.string(), "--out", out.string(), "--resume"}, dir);
  EXPECT_EQ(wrong.exit_code, 1) << wrong.describe();
  EXPECT_NE(wrong.err.find("another spec"), std::string::npos) << wrong.describe();
  // A corrupt checkpoint: a clear error, never a crash.
  {
    std::fstream f(out / "checkpoint", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    f.put('\x5a');
  }
  const CliResult corrupt = run_dem({"run", spec.string(), "--out", out.string(), "--resume"}, dir);
  EXPECT_EQ(corrupt.exit_code, 1) << corrupt.describe();
  EXPECT_NE(corrupt.err.find("checkpoint"), std::string::npos) << corrupt.describe();
}

// A checkpoint of another engine build (its "engine" section rewritten, as an
// upgrade in the middle of a run leaves it) is refused by --resume, with the
// way out named, and resumed by --resume --resume-any-engine, which says the
// bits are not promised. (The build is really the same here, so the resumed
// run's result is still the uninterrupted one's; only the label changed.)
TEST(Checkpoint, AnotherEngineBuildResumesOnlyWhenAskedTo) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}, {"output", {{"history_every", 0}}}});
  ASSERT_NO_FATAL_FAILURE(run_through(dir, spec));
  const fs::path out = dir / "upgraded";
  const fs::path ndjson = dir / "upgraded.ndjson";
  stop_at_first_progress(spec, out, ndjson);
  ASSERT_TRUE(fs::exists(out / "checkpoint")) << "the run ended before it could be stopped";
  CheckpointSections sections = read_checkpoint_file((out / "checkpoint").string());
  bool relabelled = false;
  for (auto& [name, bytes] : sections)
    if (name == "engine") {
      bytes = "0.0.1 (git 0000000)";
      relabelled = true;
    }
  ASSERT_TRUE(relabelled);
  write_checkpoint_file((out / "checkpoint").string(), sections);

  const CliResult refused = run_dem({"run", spec.string(), "--out", out.string(), "--resume"}, dir);
  EXPECT_EQ(refused.exit_code, 1) << refused.describe();
  EXPECT_NE(refused.err.find("was written by engine 0.0.1 (git 0000000)"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--resume-any-engine"), std::string::npos) << refused.err;
  EXPECT_TRUE(fs::exists(out / "checkpoint"));  // a refusal leaves it for the next try

  const CliResult alone = run_dem({"run", spec.string(), "--out", out.string(), "--resume-any-engine"}, dir);
  EXPECT_EQ(alone.exit_code, 2) << alone.describe();  // usage: it goes with --resume

  const CliResult resumed = run_dem(
      {"run", spec.string(), "--out", out.string(), "--threads", "1", "--resume", "--resume-any-engine"}, dir);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find("resuming a checkpoint of engine 0.0.1 (git 0000000)"), std::string::npos)
      << resumed.err;
  EXPECT_NE(resumed.err.find("not be the bits"), std::string::npos) << resumed.err;
  expect_same_results(dir / "through" / "result.h5", out / "result.h5");
}

// An older engine's checkpoint lacks the keys added since; its resolved spec is
// this one's minus them. --resume-any-engine resumes it when every such key is
// at its default (absent from the spec as given) and names them; a spec that
// sets one, or that differs anywhere else, is still another spec.
TEST(Checkpoint, AnotherEngineBuildsSpecMayLackKeysAddedSinceAtTheirDefaults) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}, {"output", {{"history_every", 0}}}});
  ASSERT_NO_FATAL_FAILURE(run_through(dir, spec));
  const fs::path out = dir / "older";
  stop_at_first_progress(spec, out, dir / "older.ndjson");
  ASSERT_TRUE(fs::exists(out / "checkpoint")) << "the run ended before it could be stopped";
  const CheckpointSections original = read_checkpoint_file((out / "checkpoint").string());
  // The checkpoint as an engine from before bond.yield_on_total_force wrote it.
  auto write_older = [&](bool relabel) {
    CheckpointSections sections = original;
    for (auto& [name, bytes] : sections) {
      if (name == "engine" && relabel) bytes = "0.0.1 (git 0000000)";
      if (name == "spec") {
        nlohmann::json j = nlohmann::json::parse(bytes);
        ASSERT_TRUE(j.at("bond").contains("yield_on_total_force")) << bytes;
        j["bond"].erase("yield_on_total_force");
        bytes = j.dump();
      }
    }
    write_checkpoint_file((out / "checkpoint").string(), sections);
  };
  auto resume = [&](const fs::path& with) {
    return run_dem({"run", with.string(), "--out", out.string(), "--threads", "1", "--resume",
                    "--resume-any-engine"}, dir);
  };
  // The same engine label: the spec must match exactly, as without the option.
  ASSERT_NO_FATAL_FAILURE(write_older(false));
  const CliResult same_engine = resume(spec);
  EXPECT_EQ(same_engine.exit_code, 1) << same_engine.describe();
  EXPECT_NE(same_engine.err.find("another spec"), std::string::npos) << same_engine.describe();
  // The spec sets the new key (even to its default): another spec.
  ASSERT_NO_FATAL_FAILURE(write_older(true));
  const fs::path sets = write_spec(dir, "sets.json", {{"kind", "radial"}, {"output", {{"history_every", 0}}},
                                                      {"bond", {{"yield_on_total_force", false}}}});
  const CliResult set_key = resume(sets);
  EXPECT_EQ(set_key.exit_code, 1) << set_key.describe();
  EXPECT_NE(set_key.err.find("keys this engine adds at their defaults"), std::string::npos) << set_key.describe();
  // Another value elsewhere: another spec.
  const fs::path other = write_spec(dir, "other.json", {{"kind", "radial"}, {"output", {{"history_every", 0}}},
                                                        {"radial", {{"plate_velocity", 0.02}}}});
  EXPECT_EQ(resume(other).exit_code, 1);
  EXPECT_TRUE(fs::exists(out / "checkpoint"));
  // The spec as it was: resumed, the added key named, the result the uninterrupted one's.
  const CliResult resumed = resume(spec);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find("at their defaults: /bond/yield_on_total_force"), std::string::npos) << resumed.err;
  expect_same_results(dir / "through" / "result.h5", out / "result.h5");
}

// `dem inspect` on a stopped run's checkpoint: one "contact_load" record of the
// saved state (its history row, its active contacts by kind, the plates), exit
// 0, and nothing in the run's folder changed or added; without a checkpoint,
// exit 1 and a message.
TEST(Checkpoint, InspectReportsTheSavedStateAndWritesNothing) {
  TempDir dir;
  const fs::path spec = write_spec(dir, "radial.json", {{"kind", "radial"}});
  const fs::path out = dir / "stopped";
  const fs::path ndjson = dir / "stopped.ndjson";
  stop_at_first_progress(spec, out, ndjson);
  ASSERT_TRUE(fs::exists(out / "checkpoint")) << "the run ended before it could be stopped";
  const std::string before = read_text(out / "checkpoint");
  std::vector<fs::path> files_before;
  for (const auto& e : fs::directory_iterator(out)) files_before.push_back(e.path());

  const CliResult r = run_dem({"inspect", spec.string(), "--out", out.string()}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const auto records = of_type(ndjson_records(r.out), "contact_load");
  ASSERT_EQ(records.size(), 1u) << r.out;
  const nlohmann::json& c = records[0];
  EXPECT_GT(c["step"].get<long long>(), 0);
  // The state is the run's own history row at the saved step.
  ASSERT_TRUE(c["state"].contains("step") && c["state"].contains("time")) << c["state"].dump();
  EXPECT_EQ(c["state"]["step"].get<double>(), c["step"].get<double>());
  EXPECT_EQ(c["state"]["time"].get<double>(), c["time"].get<double>());
  for (const char* kind : {"vertex_vertex", "vertex_edge", "vertex_face", "edge_edge", "wall"})
    EXPECT_TRUE(c["by_kind"].contains(kind)) << kind;
  // The shell sits between two plates: both carry it.
  EXPECT_GT(c["by_kind"]["wall"]["count"].get<int>(), 0) << c.dump();
  EXPECT_EQ(c["active_contacts"].get<int>(),
            c["by_kind"]["vertex_vertex"]["count"].get<int>() + c["by_kind"]["vertex_edge"]["count"].get<int>() +
                c["by_kind"]["vertex_face"]["count"].get<int>() + c["by_kind"]["edge_edge"]["count"].get<int>() +
                c["by_kind"]["wall"]["count"].get<int>());
  EXPECT_EQ(read_text(out / "checkpoint"), before);
  std::vector<fs::path> files_after;
  for (const auto& e : fs::directory_iterator(out)) files_after.push_back(e.path());
  EXPECT_EQ(files_after.size(), files_before.size());
  EXPECT_FALSE(fs::exists(out / "result.h5.tmp"));

  const CliResult none = run_dem({"inspect", spec.string(), "--out", (dir / "nothing").string()}, dir);
  EXPECT_EQ(none.exit_code, 1) << none.describe();
  EXPECT_NE(none.err.find("no checkpoint"), std::string::npos) << none.describe();
}

}  // namespace
}  // namespace tube::cli_test
