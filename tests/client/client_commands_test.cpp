// Whole demctl commands against a scripted server (fake_transport.hpp): the requests
// they make, what they print, and their exit codes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "commands.hpp"
#include "fake_transport.hpp"
#include "problem.hpp"

namespace tube::client {
namespace {

namespace fs = std::filesystem;
using testing::Outcome;
using testing::Scripted;

class ClientCommands : public testing::CommandTest {};

TEST_F(ClientCommands, SubmitSendsTheFileAndPrintsTheId) {
  const std::string spec = R"({"kind": "radial"})";
  server.on("POST /runs", {{201, R"({"id":"r1","state":"queued"})", "application/json", "/runs/r1"}, {}, false});
  const Outcome r = run({"submit", temp("radial.json", spec).string()});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "r1\n");
  ASSERT_EQ(server.requests.size(), 1u);
  EXPECT_EQ(server.requests[0].body, spec);  // the file's own bytes
  EXPECT_EQ(server.requests[0].content_type, "application/json");
}

TEST_F(ClientCommands, SubmitTakesTheIdFromLocationWhenTheBodyHasNone) {
  server.on("POST /runs", {{201, "{}", "application/json", "/runs/abc"}, {}, false});
  EXPECT_EQ(run({"submit", "-"}, R"({"kind":"radial"})").out, "abc\n");
}

TEST_F(ClientCommands, SubmitOfAFileThatIsNotJsonIsRefusedHereWithItsName) {
  const fs::path p = temp("broken.json", "{\"kind\": radial}");
  const Outcome r = run({"submit", p.string()});
  EXPECT_EQ(r.rc, kExitInvalidSpec);
  EXPECT_NE(r.err.find(p.string() + " is not JSON: parse error at line 1, column"), std::string::npos) << r.err;
  EXPECT_TRUE(server.requests.empty());
}

TEST_F(ClientCommands, SubmitOfAMissingFileIsAUsageError) {
  const Outcome r = run({"submit", (dir / "nope.json").string()});
  EXPECT_EQ(r.rc, kExitUsage);
  EXPECT_NE(r.err.find("cannot read"), std::string::npos);
}

TEST_F(ClientCommands, AnInvalidSpecPrintsEveryPointer) {
  server.on("POST /runs", 422,
            R"({"title":"Invalid run spec","status":422,"detail":"the spec has 1 error",
                "errors":[{"pointer":"/contact/kn","message":"must be > 0"}]})",
            "application/problem+json");
  const Outcome r = run({"submit", temp("bad.json", R"({"kind":"radial","contact":{"kn":-1}})").string()});
  EXPECT_EQ(r.rc, kExitInvalidSpec);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("Invalid run spec (HTTP 422): the spec has 1 error\n  /contact/kn: must be > 0\n"),
            std::string::npos)
      << r.err;
}

TEST_F(ClientCommands, SubmitWaitFollowsTheEventsToSuccess) {
  server.on("POST /runs", 201, R"({"id":"r1"})");
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"queued","progress":0})");
  server.on("GET /runs/r1/events", events({"event: state\ndata: {\"state\":\"running\"}\n\n",
                                           "event: progress\ndata: {\"progress\":0.5}\n\nevent: pro",
                                           "gress\ndata: {\"progress\":0.9}\n\n",
                                           "event: state\ndata: {\"state\":\"succeeded\"}\n\n",
                                           "event: never\ndata: {\"state\":\"failed\"}\n\n"}));
  const Outcome r = run({"submit", "-", "--wait"}, R"({"kind":"radial"})");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "r1\n");
  EXPECT_NE(r.err.find("r1 [###############---------------]  50.0% running"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("100.0% succeeded"), std::string::npos) << r.err;
  EXPECT_EQ(slept, 0);
}

TEST_F(ClientCommands, WatchPrintsLinesAndFailsWithTheRunsError) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running","progress":0.1})");
  server.on("GET /runs/r1/events", events({"event: progress\ndata: {\"progress\":0.1}\n\n",
                                           "event: progress\ndata: {\"fraction\":0.25,\"eta_seconds\":12.4}\n\n",
                                           "event: state\ndata: {\"state\":\"failed\"}\n\n"}));
  // The failed event carries no message: watch fetches the run for it.
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"failed","error":"excessive overlap at step 900"})");
  const Outcome r = run({"watch", "r1"});
  EXPECT_EQ(r.rc, kExitRunFailed);
  EXPECT_EQ(r.out, "progress 10.0%\nstate running\nprogress 25.0% eta 12 s\nstate failed\n");
  EXPECT_NE(r.err.find("run r1 failed: excessive overlap at step 900"), std::string::npos) << r.err;
}

TEST_F(ClientCommands, WatchOfAFinishedRunEndsAtOnce) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"canceled"})");
  const Outcome r = run({"watch", "r1"});
  EXPECT_EQ(r.rc, kExitRunFailed);
  EXPECT_EQ(r.out, "state canceled\n");
  EXPECT_EQ(server.requests.size(), 1u);
}

TEST_F(ClientCommands, WatchReconnectsAfterTheStreamDrops) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running","progress":0.2})");
  server.on("GET /runs/r1/events", Scripted{{}, {}, /*drop=*/true});
  server.on("GET /runs/r1/events", events({"data: {\"state\":\"succeeded\"}\n\n"}));
  const Outcome r = run({"watch", "r1"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "progress 20.0%\nstate running\nstate succeeded\n");
  EXPECT_GT(slept, 0);
}

TEST_F(ClientCommands, WatchPollsWhenThereIsNoEventStream) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running","progress":0.2})");
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running","progress":0.6})");
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"succeeded","progress":1})");
  server.on("GET /runs/r1/events", 501, R"({"title":"Not Implemented","status":501})");
  const Outcome r = run({"watch", "r1"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "progress 20.0%\nstate running\nprogress 60.0%\nprogress 100.0%\nstate succeeded\n");
  EXPECT_EQ(std::count_if(server.requests.begin(), server.requests.end(),
                          [](const HttpRequest& q) { return q.path == "/runs/r1/events"; }),
            1);
}

TEST_F(ClientCommands, WatchGivesUpWhenTheServerStaysAway) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running"})");
  server.on("GET /runs/r1", Scripted{{}, {}, true});
  server.on("GET /runs/r1/events", Scripted{{}, {}, true});
  const Outcome r = run({"watch", "r1", "--retry-for", "60"});
  EXPECT_EQ(r.rc, kExitServer);
  EXPECT_NE(r.err.find("connection"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("retrying for up to 60 s"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("gave up after 60 s"), std::string::npos) << r.err;
  EXPECT_DOUBLE_EQ(slept, 60);  // pauses of 1, 2, 4, 8, 10, ... s, the last cut to the budget
}

// A restart takes longer than five one-second retries: the run goes on to succeed,
// and so must watch (it gave up with exit 7 before).
TEST_F(ClientCommands, WatchWaitsOutARestart) {
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running"})");
  server.on("GET /runs/r1/events", Scripted{{}, {}, true});
  for (int k = 0; k < 7; ++k) server.on("GET /runs/r1/events", Scripted{{}, {}, true});
  server.on("GET /runs/r1/events", events({"data: {\"state\":\"succeeded\"}\n\n"}));
  const Outcome r = run({"watch", "r1"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "state running\nstate succeeded\n");
  EXPECT_NE(r.err.find("lost the server"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("retrying for up to 300 s"), std::string::npos) << r.err;
  EXPECT_GT(slept, 5);
}

TEST_F(ClientCommands, SubmitWaitWaitsOutAProxysBadGateway) {
  server.on("POST /runs", {{201, R"({"id":"r1","state":"queued"})", "application/json", "/runs/r1"}, {}, false});
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"running"})");
  server.on("GET /runs/r1", 502, R"({"title":"Bad Gateway","status":502})");
  server.on("GET /runs/r1", 200, R"({"id":"r1","state":"succeeded"})");
  server.on("GET /runs/r1/events", 503, R"({"title":"Service Unavailable","status":503})");  // --max-sse: poll
  const Outcome r = run({"submit", "--wait", temp("radial.json", R"({"kind":"radial"})").string()});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("HTTP 502"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the server is back"), std::string::npos) << r.err;
}

TEST_F(ClientCommands, UnknownIdIsExitCode4) {
  const std::string nf = R"({"title":"Not Found","status":404,"detail":"no run nope"})";
  for (const char* key : {"GET /runs/nope", "POST /runs/nope/cancel", "GET /runs/nope/history?format=json",
                          "GET /runs/nope/log", "DELETE /runs/nope", "GET /runs/nope/result.h5"})
    server.on(key, 404, nf, "application/problem+json");
  for (const char* cmd : {"show", "cancel", "history", "log", "delete", "download", "watch"}) {
    const Outcome r = run({cmd, "nope"});
    EXPECT_EQ(r.rc, kExitNotFound) << cmd << ": " << r.err;
    EXPECT_NE(r.err.find("Not Found (HTTP 404): no run nope"), std::string::npos) << cmd << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists("nope.h5"));
}

TEST_F(ClientCommands, AuthConflictAndServerErrors) {
  server.on("GET /runs/a", 401, R"({"title":"Unauthorized","status":401})");
  server.on("POST /runs/a/cancel", 409, R"({"title":"Conflict","status":409,"detail":"run a already succeeded"})");
  server.on("POST /runs", 429, R"({"title":"Too Many Requests","status":429})");
  server.on("GET /health", 503, "starting");
  EXPECT_EQ(run({"show", "a"}).rc, kExitAuth);
  const Outcome c = run({"cancel", "a"});
  EXPECT_EQ(c.rc, kExitConflict);
  EXPECT_NE(c.err.find("run a already succeeded"), std::string::npos);
  EXPECT_EQ(run({"submit", "-"}, "{}").rc, kExitConflict);
  const Outcome h = run({"health"});
  EXPECT_EQ(h.rc, kExitServer);
  EXPECT_NE(h.err.find("HTTP 503: starting"), std::string::npos);
}

TEST_F(ClientCommands, CancelSaysWhetherTheRunIsCanceledOrBeingCanceled) {
  server.on("POST /runs/q/cancel", 200, R"({"id":"q","state":"canceled"})");
  server.on("POST /runs/r/cancel", 202, R"({"id":"r","state":"running","cancel_requested":true})");
  EXPECT_EQ(run({"cancel", "q"}).out, "q canceled\n");
  EXPECT_EQ(run({"cancel", "r"}).out, "r cancel requested\n");
}

TEST_F(ClientCommands, ListBuildsTheQueryAndPrintsATable) {
  server.on("GET /runs?state=succeeded&kind=radial&limit=2", 200,
            R"({"runs":[{"id":"b","kind":"radial","state":"succeeded","progress":1,"created":"t2"},
                        {"id":"a","kind":"radial","state":"succeeded","progress":1,"created":"t1"}],
                "next_page_token":"p2"})");
  const Outcome r = run({"list", "--state", "succeeded", "--kind", "radial", "--limit", "2"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out,
            "ID  KIND    STATE      PROGRESS  CREATED\n"
            "b   radial  succeeded  100.0%    t2\n"
            "a   radial  succeeded  100.0%    t1\n");
  EXPECT_NE(r.err.find("demctl list --page-token p2"), std::string::npos);
  server.on("GET /runs", 200, R"([])");
  const Outcome j = run({"list", "--json"});
  EXPECT_EQ(j.out, "[]\n");
}

TEST_F(ClientCommands, HistoryPassesColumnsAndFormat) {
  server.on("GET /runs/r1/history?format=csv&columns=step,plate_force", 200, "step,plate_force\n0,0\n1,2.5\n", "text/csv");
  const Outcome r = run({"history", "r1", "--csv", "--columns", "step, plate_force"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "step,plate_force\n0,0\n1,2.5\n");
  const Outcome bad = run({"history", "r1", "--columns", "step,,time"});
  EXPECT_EQ(bad.rc, kExitUsage);
  EXPECT_NE(bad.err.find("empty column name"), std::string::npos);
}

TEST_F(ClientCommands, DownloadIsAtomic) {
  server.on("GET /runs/r1/result.h5",
            Scripted{{200, "", "application/x-hdf5", ""}, {std::string("\x89HDF\r\n\x1a\n", 8), "rest"}, false});
  const fs::path out = dir / "r1.h5";
  const Outcome r = run({"download", "r1", "-o", out.string()});
  EXPECT_EQ(r.rc, 0) << r.err;
  std::ifstream f(out, std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(f)), {});
  EXPECT_EQ(got, std::string("\x89HDF\r\n\x1a\nrest", 12));
  // A failed download leaves neither the file nor its temporary.
  server.on("GET /runs/r2/result.h5", 409, R"({"title":"Conflict","status":409,"detail":"run r2 is running"})");
  const fs::path out2 = dir / "r2.h5";
  EXPECT_EQ(run({"download", "r2", "-o", out2.string()}).rc, kExitConflict);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST_F(ClientCommands, DownloadXdmfRenamesItsReferencesToTheFileWritten) {
  server.on("GET /runs/r1/result.h5",
            Scripted{{200, "", "application/x-hdf5", ""}, {std::string("\x89HDF\r\n\x1a\n", 8)}, false});
  server.on("GET /runs/r1/result.xdmf", 200,
            "<DataItem>r1.h5:/mesh/triangles</DataItem>\n<DataItem>r1.h5:/final/position</DataItem>\n",
            "application/xml");
  const fs::path out = dir / "sample.h5";
  const Outcome r = run({"download", "r1", "-o", out.string(), "--xdmf"});
  EXPECT_EQ(r.rc, 0) << r.err;
  std::ifstream f(dir / "sample.xdmf", std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(f)), {});
  EXPECT_EQ(got, "<DataItem>sample.h5:/mesh/triangles</DataItem>\n<DataItem>sample.h5:/final/position</DataItem>\n");
  // Without -o the server's names are kept; a run without an XDMF file is a 404 (exit 4),
  // and only its result.h5 is written.
  server.on("GET /runs/r2/result.h5",
            Scripted{{200, "", "application/x-hdf5", ""}, {std::string("\x89HDF\r\n\x1a\n", 8)}, false});
  server.on("GET /runs/r2/result.xdmf", 404, R"({"title":"Not Found","status":404,"detail":"run r2 has no result.xdmf"})");
  const fs::path out2 = dir / "r2.h5";
  const Outcome missing = run({"download", "r2", "-o", out2.string(), "--xdmf"});
  EXPECT_EQ(missing.rc, kExitNotFound) << missing.err;
  EXPECT_TRUE(fs::exists(out2));
  EXPECT_FALSE(fs::exists(dir / "r2.xdmf"));
}

TEST_F(ClientCommands, ShowLogHealthAndIdsAreEncoded) {
  server.on("GET /runs/a%2Fb", 200, R"({"id":"a/b","state":"queued"})");
  EXPECT_EQ(run({"show", "a/b"}).out, "{\n  \"id\": \"a/b\",\n  \"state\": \"queued\"\n}\n");
  server.on("GET /runs/r1/log", 200, "dem: step 10\ndem: done", "text/plain");
  EXPECT_EQ(run({"log", "r1"}).out, "dem: step 10\ndem: done\n");
  server.on("GET /health", 200, R"({"status":"ok"})");
  EXPECT_EQ(run({"health"}).rc, 0);
  server.on("DELETE /runs/r1", 204, "");
  const Outcome d = run({"delete", "r1"});
  EXPECT_EQ(d.rc, 0);
  EXPECT_EQ(d.out, "");
}

}  // namespace
}  // namespace tube::client
