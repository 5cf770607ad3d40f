// The engine children and signals (a real dem-server, real `dem` children, real
// signals). The server blocks SIGTERM/SIGINT and ignores SIGPIPE for itself; its
// children must not inherit that, or a cancel waits out the grace period and kills
// without a checkpoint, a graceful stop loses the work since the last periodic
// checkpoint, and the parent-death signal does nothing. Shown here:
// - a child starts with no blocked or ignored signals, no inherited socket, in its
//   run folder;
// - cancel: the engine stops on SIGTERM (exit 143) with a checkpoint, long before a
//   60 s grace period would have run out;
// - a graceful stop with no periodic checkpoint yet: the engines write their SIGTERM
//   checkpoints, the next start resumes from them, and the history is row for row
//   (same bits) the history of an uninterrupted run;
// - kill -9 of the server: its engine dies with it (SIGKILL from PR_SET_PDEATHSIG)
//   without writing another byte, and the next start resumes the run to the same
//   history, no row lost or repeated.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

// A radial run of a few seconds with a row every plate step of 2 um: long enough to
// be interrupted mid-way, its history the yardstick of "no row lost or repeated".
json spec() {
  return {{"kind", "radial"}, {"threads", 1}, {"name", "signals"}, {"output", {{"history_every", 2e-4}}}};
}

pid_t engine_pid(const fs::path& data, const std::string& id) {
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < end) {
    const std::string text = read_text(data / "runs" / id / "child.pid");
    if (!text.empty()) {
      const pid_t pid = static_cast<pid_t>(std::stol(text));
      // Past exec: the process is the engine, no longer the forked server.
      std::error_code ec;
      if (fs::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec).filename() == "dem") return pid;
    }
    std::this_thread::sleep_for(10ms);
  }
  return -1;
}

bool alive(pid_t pid) {
  if (::kill(pid, 0) != 0) return false;
  const std::string stat = read_text("/proc/" + std::to_string(pid) + "/stat");
  const auto rp = stat.rfind(')');
  return rp != std::string::npos && rp + 2 < stat.size() && stat[rp + 2] != 'Z';
}

std::uint64_t status_mask(pid_t pid, const std::string& field) {
  std::istringstream in(read_text("/proc/" + std::to_string(pid) + "/status"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(field + ":", 0) == 0) return std::stoull(line.substr(field.size() + 1), nullptr, 16);
  ADD_FAILURE() << "no " << field << " in /proc/" << pid << "/status";
  return ~0ull;
}

// Waits until the run has stored at least `rows` history rows.
void wait_rows(httplib::Client& c, const std::string& id, std::size_t rows) {
  const auto end = std::chrono::steady_clock::now() + 90s;
  while (std::chrono::steady_clock::now() < end) {
    const json h = body_json(c.Get(("/runs/" + id + "/history?columns=step").c_str()));
    if (h.is_object() && h["rows"].size() >= rows) return;
    std::this_thread::sleep_for(50ms);
  }
  ADD_FAILURE() << "run " << id << " did not store " << rows << " rows";
}

std::string history_text(httplib::Client& c, const std::string& id) {
  auto r = c.Get(("/runs/" + id + "/history").c_str());
  return r && r->status == 200 ? r->body : std::string();
}

std::uint64_t bit(int sig) { return 1ull << (sig - 1); }

}  // namespace

TEST(server_signals, TheEngineStartsWithCleanSignalsAndNoServerSockets) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  Server srv(data);
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  const pid_t pid = engine_pid(data, id);
  ASSERT_GT(pid, 0);
  EXPECT_EQ(status_mask(pid, "SigBlk"), 0u) << "blocked signals inherited from the server";
  const std::uint64_t ignored = status_mask(pid, "SigIgn");
  EXPECT_EQ(ignored & (bit(SIGPIPE) | bit(SIGTERM) | bit(SIGINT)), 0u) << std::hex << ignored;
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd")) {
    std::error_code ec;
    const std::string target = fs::read_symlink(fd.path(), ec).string();
    EXPECT_EQ(target.rfind("socket:", 0), std::string::npos) << "fd " << fd.path().filename() << " is " << target;
  }
  std::error_code ec;
  EXPECT_EQ(fs::read_symlink("/proc/" + std::to_string(pid) + "/cwd", ec), fs::canonical(data / "runs" / id));
  c.Post(("/runs/" + id + "/cancel").c_str());
  wait_state(c, id, {"canceled"}, 60s);
}

TEST(server_signals, CancelStopsTheEngineOnSigtermWithACheckpoint) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  // Periodic checkpoints once an hour: none in this test but the SIGTERM's.
  Server srv(data, {"--cancel-grace", "60", "--checkpoint-every", "3600"});
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  wait_rows(c, id, 3);  // the engine is in its loop, its SIGTERM handler set
  ASSERT_GT(engine_pid(data, id), 0);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Post(("/runs/" + id + "/cancel").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  const json run = wait_state(c, id, {"canceled"}, 90s);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "cancel took " << took << " s (grace 60 s)\n";
  EXPECT_EQ(run["exit_status"], 143) << run.dump(2);  // 128 + SIGTERM: the engine's own exit, not SIGKILL's 137
  EXPECT_EQ(run["error"], "canceled while running: the engine stopped on SIGTERM (exit code 143); its checkpoint "
                          "is kept");
  EXPECT_LT(took, 60);
  // No periodic one yet: this is the one the SIGTERM made.
  EXPECT_TRUE(fs::exists(data / "runs" / id / "checkpoint"));
}

TEST(server_signals, GracefulStopResumesFromTheSigtermCheckpoints) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  // Periodic checkpoints once an hour: a resume can only start from the SIGTERM's
  // (--checkpoint-every 0 would make the engine write none at all).
  const std::vector<std::string> opts = {"--checkpoint-every", "3600", "--cancel-grace", "60"};
  std::string reference, id;
  {
    Server srv(data, opts);
    auto c = srv.client();
    const std::string ref = submit(c, spec());
    ASSERT_EQ(wait_state(c, ref, {"succeeded", "failed"}, 120s)["state"], "succeeded");
    reference = history_text(c, ref);
    id = submit(c, spec());
    wait_rows(c, id, 20);
    ASSERT_EQ(srv.stop(), 0);
    EXPECT_NE(srv.log().find("stopping (running runs are checkpointed"), std::string::npos);
  }
  EXPECT_TRUE(fs::exists(data / "runs" / id / "checkpoint"));
  {
    Server srv(data, opts);
    auto c = srv.client();
    const json run = wait_state(c, id, {"succeeded", "failed"}, 120s);
    ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["attempts"], 1);  // the stop was not the run's failure
    const std::string log = c.Get(("/runs/" + id + "/log").c_str())->body;
    EXPECT_NE(log.find("attempt 1, resuming from the checkpoint"), std::string::npos) << log;
    EXPECT_NE(log.find("resumed from"), std::string::npos) << log;
    EXPECT_EQ(history_text(c, id), reference) << "rows lost or repeated across the stop";
  }
}

TEST(server_signals, KillNineOfTheServerEndsItsEnginesAtOnce) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  std::string reference, id;
  {
    Server srv(data, {}, port);
    auto c = srv.client();
    const std::string ref = submit(c, spec());
    ASSERT_EQ(wait_state(c, ref, {"succeeded", "failed"}, 120s)["state"], "succeeded");
    reference = history_text(c, ref);
    id = submit(c, spec());
    wait_rows(c, id, 20);
    // A checkpoint the server has committed (its rows stored) to resume from (a
    // server before commits has only the engine's own, past 5 s).
    const auto t_wait = std::chrono::steady_clock::now();
    const fs::path dir = data / "runs" / id;
    while (!fs::exists(dir / "checkpoint.committed") &&
           !(fs::exists(dir / "checkpoint") && std::chrono::steady_clock::now() - t_wait > 5s) &&
           std::chrono::steady_clock::now() - t_wait < 60s)
      std::this_thread::sleep_for(10ms);
    const pid_t engine = engine_pid(data, id);
    ASSERT_GT(engine, 0);
    const fs::path log = data / "runs" / id / "log";
    const auto log_size = fs::file_size(log);
    const auto t0 = std::chrono::steady_clock::now();
    srv.kill9();
    while (alive(engine) && std::chrono::steady_clock::now() - t0 < 20s) std::this_thread::sleep_for(5ms);
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "the engine was gone " << took << " s after the server's kill -9\n";
    EXPECT_FALSE(alive(engine));
    // Killed, not ended by a failing write of its own (which it would report in its log).
    EXPECT_EQ(fs::file_size(log), log_size) << read_text(log);
  }
  {
    Server srv(data, {}, port);
    auto c = srv.client();
    const json run = wait_state(c, id, {"succeeded", "failed"}, 120s);
    ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["attempts"], 2);
    const std::string log = c.Get(("/runs/" + id + "/log").c_str())->body;
    EXPECT_NE(log.find("resumed from"), std::string::npos) << log;
    EXPECT_EQ(history_text(c, id), reference) << "rows lost or repeated across the kill";
  }
}
