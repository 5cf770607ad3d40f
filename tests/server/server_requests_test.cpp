// Requests a user can get wrong, and what the server says back (a real dem-server):
// - a query parameter a route does not take is a 400 naming it (it was ignored: a
//   typo listed every run);
// - a deposition that oedometers name as their sample cannot be deleted (409 naming
//   them) until they are gone;
// - no server path reaches the user: not in an oedometer's stored spec (its
//   result.h5 keeps `sample.run`), its log, or the errors of a missing web page;
// - how an engine ended reads as English ("the engine was killed by signal 9 ...").
#include <gtest/gtest.h>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

void expect_400_naming(httplib::Client& c, const std::string& path, const std::string& name) {
  auto r = c.Get(path.c_str());
  ASSERT_TRUE(r) << path;
  EXPECT_EQ(r->status, 400) << path << ": " << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << path;
  const json p = body_json(r);
  ASSERT_TRUE(p.is_object()) << r->body;
  EXPECT_NE(p["detail"].get<std::string>().find("'" + name + "'"), std::string::npos) << path << ": " << r->body;
}

}  // namespace

TEST(server_requests, UnknownQueryParametersAre400) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string id = submit(c, radial_spec());
  ASSERT_EQ(wait_state(c, id, {"succeeded", "failed"})["state"], "succeeded");
  expect_400_naming(c, "/runs?stat=running", "stat");
  expect_400_naming(c, "/runs?state=running&limt=5", "limt");
  expect_400_naming(c, "/runs?state=running&state=queued", "state");
  expect_400_naming(c, "/runs/" + id + "/history?column=step", "column");
  expect_400_naming(c, "/runs/" + id + "/history?format=csv&fromat=json", "fromat");
  // The parameters they take still work.
  EXPECT_EQ(c.Get("/runs?state=succeeded&kind=radial&limit=5")->status, 200);
  EXPECT_EQ(c.Get(("/runs/" + id + "/history?columns=step&format=csv").c_str())->status, 200);
}

TEST(server_requests, ADepositionWithOedometersOnItIsNotDeleted) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  Server srv(data);
  auto c = srv.client();
  const std::string dep = submit(c, deposition_spec());
  ASSERT_EQ(wait_state(c, dep, {"succeeded", "failed"})["state"], "succeeded");
  const std::string oed = submit(c, oedometer_spec({{"run", dep}}));
  const json run = wait_state(c, oed, {"succeeded", "failed"}, 120s);
  ASSERT_EQ(run["state"], "succeeded") << run.dump(2);

  auto r = c.Delete(("/runs/" + dep).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_EQ(body_json(r)["detail"], "run " + dep + " is the sample of 1 oedometer run: " + oed + "; delete it first");
  EXPECT_TRUE(fs::exists(data / "runs" / dep / "result.h5"));
  EXPECT_EQ(body_json(c.Get(("/runs/" + dep).c_str()))["state"], "succeeded");
  // The oedometer first, then its sample.
  EXPECT_EQ(c.Delete(("/runs/" + oed).c_str())->status, 204);
  EXPECT_EQ(c.Delete(("/runs/" + dep).c_str())->status, 204);
  EXPECT_FALSE(fs::exists(data / "runs" / dep));
  // An oedometer on a deposition that is gone is refused at submit.
  auto gone = post_json(c, "/runs", oedometer_spec({{"run", dep}}));
  EXPECT_EQ(gone->status, 422) << gone->body;
}

TEST(server_requests, NoServerPathReachesTheUser) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  Server srv(data, {"--web-root", (dir.path() / "no-web").string()});
  auto c = srv.client();
  const std::string root = dir.path().string();  // every server path of this test is below it
  const std::string dep = submit(c, deposition_spec());
  ASSERT_EQ(wait_state(c, dep, {"succeeded", "failed"})["state"], "succeeded");
  const std::string oed = submit(c, oedometer_spec({{"run", dep}}));
  ASSERT_EQ(wait_state(c, oed, {"succeeded", "failed"}, 120s)["state"], "succeeded");
  // The HDF5 file holds the spec as JSON text (and the summary): no path in its bytes.
  const std::string h5 = c.Get(("/runs/" + oed + "/result.h5").c_str())->body;
  ASSERT_GT(h5.size(), 1000u);
  EXPECT_EQ(h5.find(root), std::string::npos) << "a server path in result.h5";
  EXPECT_NE(h5.find("\"run\":\"" + dep + "\""), std::string::npos) << "result.h5's spec does not name the sample run";
  EXPECT_EQ(h5.find("\"file\""), std::string::npos);
  for (const std::string& path : {"/runs/" + oed, "/runs/" + oed + "/log", "/runs/" + dep + "/log", std::string("/"),
                                  "/runs/" + oed + "/history"}) {
    auto r = c.Get(path.c_str());
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->body.find(root), std::string::npos) << path << ": " << r->body.substr(0, 2000);
  }
}

TEST(server_requests, HowTheEngineEndedReadsAsEnglish) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  Server srv(data);
  auto c = srv.client();
  const std::string id = submit(c, slow_radial_spec());
  wait_state(c, id, {"running"});
  pid_t pid = -1;
  for (int k = 0; k < 500 && pid <= 0; ++k) {
    const std::string t = read_text(data / "runs" / id / "child.pid");
    if (!t.empty()) pid = static_cast<pid_t>(std::stol(t));
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_GT(pid, 0);
  std::this_thread::sleep_for(300ms);
  ::kill(pid, SIGKILL);
  const json run = wait_state(c, id, {"failed", "succeeded"});
  EXPECT_EQ(run["exit_status"], 137);
  EXPECT_EQ(run["error"].get<std::string>().rfind("the engine was killed by signal 9 (SIGKILL, Killed)", 0), 0u)
      << run["error"];
}
