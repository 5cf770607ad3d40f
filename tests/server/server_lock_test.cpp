// One server per port and one per data folder: a second dem-server on a port in use
// fails at start, and so does one on a data folder another server owns (it would
// kill the first one's engines in its recovery), naming the owner's pid; the lock
// goes with its process, however it ends.
#include <gtest/gtest.h>

#include <future>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

pid_t engine_pid(const fs::path& data, const std::string& id) {
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < end) {
    const std::string text = read_text(data / "runs" / id / "child.pid");
    if (!text.empty()) return static_cast<pid_t>(std::stol(text));
    std::this_thread::sleep_for(20ms);
  }
  return -1;
}

}  // namespace

TEST(server_lock, APortInUseIsAnErrorAtStart) {
  TempDir dir;
  const int port = free_port();
  Server first(dir.path() / "a", {}, port);
  auto c = first.client();
  const std::string id = submit(c, radial_spec());
  // Another data folder, the same port: it must not start, and while it tries (or,
  // broken, serves for 10 s) every request still reaches the first server: the
  // kernel split them between the two with httplib's SO_REUSEPORT.
  auto second = std::async(std::launch::async, [&] {
    return run_server_command({"--port", std::to_string(port), "--data", (dir.path() / "b").string()}, dir.path(), 10);
  });
  std::this_thread::sleep_for(2s);
  int elsewhere = 0;
  for (int k = 0; k < 12; ++k) {  // each a new connection
    const json runs = body_json(first.client().Get("/runs"));
    if (!runs.is_object() || runs["runs"].size() != 1u || runs["runs"][0]["id"] != id) ++elsewhere;
  }
  EXPECT_EQ(elsewhere, 0) << "requests reached another server";
  const Output out = second.get();
  EXPECT_EQ(out.code, 1) << out.err;
  EXPECT_NE(out.err.find("cannot listen on 127.0.0.1:" + std::to_string(port) + ": the port is in use"),
            std::string::npos)
      << out.err;
}

TEST(server_lock, ADataFolderBelongsToOneServer) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  Server first(data);
  auto c = first.client();
  const std::string id = submit(c, slow_radial_spec());
  wait_state(c, id, {"running"});
  const pid_t engine = engine_pid(data, id);
  ASSERT_GT(engine, 0);

  const auto second = run_server_command({"--port", "0", "--data", data.string()}, dir.path(), 30);
  EXPECT_EQ(second.code, 1) << second.err;
  EXPECT_NE(second.err.find("is in use by pid " + std::to_string(first.pid()) + " (dem-server serve"),
            std::string::npos)
      << second.err;
  // The first server's run goes on: its engine was not touched.
  EXPECT_EQ(::kill(engine, 0), 0) << "the second server killed the first one's engine";
  EXPECT_EQ(body_json(c.Get(("/runs/" + id).c_str()))["state"], "running");
  EXPECT_EQ(read_text(data / "runs" / id / "child.pid"), std::to_string(engine) + "\n");
  // An admin command that needs the folder to itself is refused the same way.
  const auto prune = run_server_command({"prune", "--data", data.string(), "--older-than", "0"}, dir.path(), 30);
  EXPECT_EQ(prune.code, 1) << prune.err;
  EXPECT_NE(prune.err.find("in use by pid " + std::to_string(first.pid())), std::string::npos) << prune.err;

  // The kernel drops the lock with its process, even a killed one: the next server
  // starts, and takes the run up again.
  first.kill9();
  Server next(data);
  auto n = next.client();
  const json run = wait_state(n, id, {"running", "succeeded"}, 60s);
  EXPECT_EQ(run["attempts"], 2) << run.dump(2);
  n.Post(("/runs/" + id + "/cancel").c_str());
  wait_state(n, id, {"canceled", "succeeded"}, 60s);
}
