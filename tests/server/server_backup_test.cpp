// Backup, restore and retention of a data folder (a real dem-server and the
// `dem-server backup|restore|prune` commands):
// - a backup of a live server, with a finished run and one still running, restored
//   into a new folder: a server there has the same finished run (JSON, history,
//   result.h5 bytes) and resumes the interrupted one to success with a history
//   whose steps never repeat or go back;
// - prune deletes finished runs older than N days (--dry-run only lists them), keeps
//   unfinished runs and a deposition a kept run needs, and removes orphan folders.
#include <gtest/gtest.h>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

std::string get(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  return r && r->status == 200 ? r->body : "(HTTP " + std::to_string(r ? r->status : 0) + ")";
}

json without_volatile(json run) {
  run.erase("progress_detail");
  return run;
}

}  // namespace

TEST(server_backup, ABackupOfALiveServerRestoresTheSameRuns) {
  TempDir dir;
  const fs::path data = dir.path() / "data", out = dir.path() / "backup", restored = dir.path() / "restored";
  Server live(data, {"--checkpoint-every", "0.2"});
  auto c = live.client();
  const std::string done = submit(c, radial_spec());
  ASSERT_EQ(wait_state(c, done, {"succeeded", "failed"})["state"], "succeeded");
  const std::string running = submit(c, long_radial_spec());
  // Mid-run, with a checkpoint the server has committed.
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (!fs::exists(data / "runs" / running / "checkpoint.committed") && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(fs::exists(data / "runs" / running / "checkpoint.committed"));

  const auto b = run_server_command({"backup", "--data", data.string(), out.string()}, dir.path(), 120);
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_NE(b.out.find("backed up 2 run(s)"), std::string::npos) << b.out;
  EXPECT_TRUE(fs::exists(out / "BACKUP"));
  EXPECT_EQ(live.client().Get("/health")->status, 200);  // the server ran on, undisturbed

  const auto r = run_server_command({"restore", out.string(), "--data", restored.string()}, dir.path(), 120);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("restored 2 run(s)"), std::string::npos) << r.out;
  // Into a folder that is not empty: refused.
  const auto again = run_server_command({"restore", out.string(), "--data", restored.string()}, dir.path(), 60);
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("is not empty"), std::string::npos) << again.err;

  Server copy(restored);  // beside the live one: another folder, another port
  auto rc = copy.client();
  EXPECT_EQ(without_volatile(body_json(rc.Get(("/runs/" + done).c_str()))),
            without_volatile(body_json(c.Get(("/runs/" + done).c_str()))));
  EXPECT_EQ(get(rc, "/runs/" + done + "/history"), get(c, "/runs/" + done + "/history"));
  const std::string h5 = get(rc, "/runs/" + done + "/result.h5");
  EXPECT_GT(h5.size(), 2048u);
  EXPECT_EQ(h5, get(c, "/runs/" + done + "/result.h5"));
  EXPECT_EQ(get(rc, "/runs/" + done + "/log"), get(c, "/runs/" + done + "/log"));
  // The run that was running resumes in the copy, from the backed-up checkpoint.
  const json resumed = wait_state(rc, running, {"succeeded", "failed"}, 120s);
  ASSERT_EQ(resumed["state"], "succeeded") << resumed.dump(2);
  EXPECT_NE(get(rc, "/runs/" + running + "/log").find("resumed from"), std::string::npos);
  const json hist = body_json(rc.Get(("/runs/" + running + "/history?columns=step").c_str()));
  ASSERT_GT(hist["rows"].size(), 10u);
  for (std::size_t k = 1; k < hist["rows"].size(); ++k)
    ASSERT_GT(hist["rows"][k][0].get<double>(), hist["rows"][k - 1][0].get<double>()) << "row " << k;
  // And it matches the live server's run of the same spec, row for row.
  EXPECT_EQ(wait_state(c, running, {"succeeded", "failed"}, 120s)["state"], "succeeded");
  EXPECT_EQ(get(rc, "/runs/" + running + "/history"), get(c, "/runs/" + running + "/history"));
}

TEST(server_backup, PruneDeletesOldFinishedRunsOnly) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  std::string done, failed, dep, queued_oed, queued;
  {
    Server srv(data, {"--workers", "1"});
    auto c = srv.client();
    done = submit(c, radial_spec());
    failed = submit(c, json::parse(read_text(fs::path(TUBE_SOURCE_DIR) / "tests/integration/specs/run_fails_overlap.json")));
    dep = submit(c, deposition_spec());
    ASSERT_EQ(wait_state(c, dep, {"succeeded", "failed"})["state"], "succeeded");
    ASSERT_EQ(wait_state(c, failed, {"succeeded", "failed"})["state"], "failed");
    // One worker busy with a long run: the oedometer on `dep` waits in the queue.
    queued = submit(c, slow_radial_spec());
    wait_state(c, queued, {"running"});
    queued_oed = submit(c, oedometer_spec({{"run", dep}}));
    EXPECT_EQ(srv.stop(), 0);
  }
  fs::create_directories(data / "runs" / std::string(32, 'a'));  // a folder no run owns
  std::ofstream(data / "runs" / std::string(32, 'a') / "log") << "orphan";

  const auto dry = run_server_command({"prune", "--data", data.string(), "--older-than", "0", "--dry-run"}, dir.path(), 60);
  ASSERT_EQ(dry.code, 0) << dry.err;
  EXPECT_NE(dry.out.find("would delete " + done + " radial succeeded"), std::string::npos) << dry.out;
  EXPECT_NE(dry.out.find("would delete " + failed), std::string::npos) << dry.out;
  EXPECT_TRUE(fs::exists(data / "runs" / done / "result.h5"));

  const auto keep = run_server_command({"prune", "--data", data.string(), "--older-than", "7"}, dir.path(), 60);
  ASSERT_EQ(keep.code, 0) << keep.err;
  EXPECT_NE(keep.out.find("deleted 0 run(s)"), std::string::npos) << keep.out;  // nothing is a week old

  const auto p = run_server_command({"prune", "--data", data.string(), "--older-than", "0"}, dir.path(), 60);
  ASSERT_EQ(p.code, 0) << p.err;
  EXPECT_NE(p.out.find("deleted " + done), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("kept " + dep + ": the sample of 1 run(s) not pruned (" + queued_oed + ")"), std::string::npos)
      << p.out;
  EXPECT_NE(p.out.find("deleted 2 run(s)"), std::string::npos) << p.out;
  EXPECT_NE(p.out.find("no run owns it"), std::string::npos) << p.out;
  EXPECT_FALSE(fs::exists(data / "runs" / done));
  EXPECT_FALSE(fs::exists(data / "runs" / std::string(32, 'a')));
  EXPECT_TRUE(fs::exists(data / "runs" / dep / "result.h5"));

  Server srv(data);
  auto c = srv.client();
  EXPECT_EQ(c.Get(("/runs/" + done).c_str())->status, 404);
  EXPECT_EQ(c.Get(("/runs/" + failed).c_str())->status, 404);
  EXPECT_EQ(body_json(c.Get(("/runs/" + dep).c_str()))["state"], "succeeded");
  // The queued runs were left alone and run now.
  EXPECT_EQ(wait_state(c, queued_oed, {"succeeded", "failed"}, 120s)["state"], "succeeded");
}
