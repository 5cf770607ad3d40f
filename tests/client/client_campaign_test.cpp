// demctl's campaign commands against a scripted server (fake_transport.hpp): the
// command line, the requests, the progress of `campaign submit --wait`, the stats
// table and the exit codes.
#include <gtest/gtest.h>

#include "campaign_commands.hpp"
#include "commands.hpp"
#include "fake_transport.hpp"
#include "problem.hpp"

namespace tube::client {
namespace {

using nlohmann::json;
using testing::Outcome;
using testing::Scripted;

Args parse(std::vector<std::string> argv) {
  return parse_args(argv, [](const char*) -> const char* { return nullptr; });
}

class ClientCampaign : public testing::CommandTest {
 protected:
  static std::string campaign(const std::string& state, int finished, double progress, int failed = 0) {
    json k = {{"id", "k1"},
              {"state", state},
              {"members_total", 2},
              {"finished", finished},
              {"progress", progress},
              {"counts", {{"queued", 2 - finished}, {"running", 0}, {"succeeded", finished - failed}, {"failed", failed}, {"canceled", 0}}},
              {"members",
               {{{"id", "r1"}, {"stage", "base"}, {"state", failed ? "failed" : "succeeded"}, {"error", failed ? json("overlap too deep") : json(nullptr)}},
                {{"id", "r2"}, {"stage", "base"}, {"state", finished == 2 ? "succeeded" : "queued"}, {"error", nullptr}}}}};
    return k.dump();
  }
};

TEST(ClientCampaignArgs, TwoWordCommands) {
  Args a = parse({"campaign", "submit", "sweep.json", "--wait"});
  EXPECT_EQ(a.command, "campaign submit");
  EXPECT_EQ(a.positional, std::vector<std::string>{"sweep.json"});
  EXPECT_TRUE(a.flag("--wait"));
  a = parse({"campaign", "stats", "k1", "--fields", "n,e"});
  EXPECT_EQ(a.command, "campaign stats");
  EXPECT_EQ(a.value("--fields"), "n,e");
  EXPECT_EQ(parse({"campaign", "list", "--json"}).command, "campaign list");
  EXPECT_THROW(parse({"campaign"}), UsageError);
  EXPECT_THROW(parse({"campaign", "frob", "k1"}), UsageError);
  EXPECT_THROW(parse({"campaign", "show"}), UsageError);                 // needs ID
  EXPECT_THROW(parse({"campaign", "table", "k1", "--wait"}), UsageError);  // not its option
  EXPECT_TRUE(parse({"campaign", "--help"}).help);
}

TEST_F(ClientCampaign, SubmitWaitShowsOneBarAndSucceeds) {
  server.on("POST /campaigns", 201, R"({"id":"k1","members_total":2})");
  server.on("GET /campaigns/k1", 200, campaign("queued", 0, 0));
  server.on("GET /campaigns/k1", 200, campaign("running", 1, 0.6));
  server.on("GET /campaigns/k1", 200, campaign("succeeded", 2, 1));
  const Outcome r = run({"campaign", "submit", "-", "--wait"}, R"({"base": {"kind": "radial"}, "seeds": 2})");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "k1\n");
  EXPECT_NE(r.err.find("campaign k1 [------------------------------]   0.0% queued 0/2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("campaign k1 [##################------------]  60.0% running 1/2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("100.0% succeeded 2/2"), std::string::npos) << r.err;
  EXPECT_EQ(server.requests[0].body, R"({"base": {"kind": "radial"}, "seeds": 2})");
  EXPECT_DOUBLE_EQ(slept, 2.0);  // one poll a second
}

TEST_F(ClientCampaign, SubmitWaitExitsOneAndNamesTheFailedMembers) {
  server.on("POST /campaigns", 201, R"({"id":"k1","members_total":2})");
  server.on("GET /campaigns/k1", Scripted{{}, {}, true});  // the server restarts: retried
  server.on("GET /campaigns/k1", 200, campaign("failed", 2, 1, 1));
  const Outcome r = run({"campaign", "submit", "-", "--wait"}, R"({"base": {"kind": "radial"}})");
  EXPECT_EQ(r.rc, kExitRunFailed) << r.err;
  EXPECT_NE(r.err.find("failed 2/2, 1 failed"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 of 2 members succeeded"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("r1 base failed: overlap too deep"), std::string::npos) << r.err;
}

TEST_F(ClientCampaign, SubmitRefusesAFileThatIsNotJsonAndShowsTheServersPointers) {
  EXPECT_EQ(run({"campaign", "submit", "-"}, "{base").rc, kExitInvalidSpec);
  EXPECT_TRUE(server.requests.empty());
  server.on("POST /campaigns", 422,
            R"x({"title":"Unprocessable Content","status":422,"detail":"the campaign is not valid: 1 problem(s)",)x"
            R"x("errors":[{"pointer":"/vary/0/pointer","message":"names no property"}]})x",
            "application/problem+json");
  const Outcome r = run({"campaign", "submit", "-"}, R"({"base": {"kind": "radial"}})");
  EXPECT_EQ(r.rc, kExitInvalidSpec);
  EXPECT_NE(r.err.find("/vary/0/pointer: names no property"), std::string::npos) << r.err;
}

TEST_F(ClientCampaign, TableAsksForCsvAndTheColumnsEncoded) {
  server.on("GET /campaigns/k1/table?format=csv&columns=id,%2Fdeposition%2Ffriction", 200, "id,/deposition/friction\nr1,0.1\n",
            "text/csv");
  const Outcome r = run({"campaign", "table", "k1", "--csv", "--columns", "id, /deposition/friction"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out, "id,/deposition/friction\nr1,0.1\n");
}

TEST_F(ClientCampaign, CancelAndDeleteMapTheirAnswers) {
  server.on("POST /campaigns/k1/cancel", 202, R"({"id":"k1","cancel_requested":true})");
  EXPECT_EQ(run({"campaign", "cancel", "k1"}).out, "k1 cancel requested\n");
  server.on("POST /campaigns/k2/cancel", 409, R"({"title":"Conflict","status":409,"detail":"finished"})", "application/problem+json");
  EXPECT_EQ(run({"campaign", "cancel", "k2"}).rc, kExitConflict);
  server.on("DELETE /campaigns/k1", 204, "");
  EXPECT_EQ(run({"campaign", "delete", "k1"}).rc, 0);
  server.on("DELETE /campaigns/k3", 404, R"({"title":"Not Found","status":404,"detail":"no campaign"})", "application/problem+json");
  EXPECT_EQ(run({"campaign", "delete", "k3"}).rc, kExitNotFound);
}

TEST(ClientCampaignFormat, StatsTable) {
  const json stats = json::parse(R"({
    "parameters": ["/deposition/friction"],
    "groups": [{"stage": "base", "kind": "deposition", "point": {"/deposition/friction": 0.08},
                "succeeded": 3, "failed": 1, "canceled": 0, "unfinished": 0,
                "fields": {"number_density": {"count": 3, "mean": 36532.3437, "std": 177.0959, "min": 36407.1, "max": 36657.6},
                           "steps": {"count": 1, "mean": 4721, "std": null, "min": 4721, "max": 4721}}}]})");
  EXPECT_EQ(stats_text(stats, {}),
            "base deposition deposition/friction=0.08: 3 succeeded, 1 failed, 0 canceled, 0 unfinished\n"
            "  FIELD           N  MEAN     SD       MIN      MAX\n"
            "  number_density  3  36532.3  177.096  36407.1  36657.6\n"
            "  steps           1  4721     -        4721     4721\n"
            "(SD: sample standard deviation, n - 1; N: succeeded members with the field)\n");
  EXPECT_EQ(stats_text(stats, {"steps"}).find("number_density"), std::string::npos);
}

TEST(ClientCampaignFormat, CampaignList) {
  const json list = json::parse(R"({"campaigns": [{"id": "k1", "name": "sweep", "state": "running",
    "members_total": 15, "finished": 4, "created_at": "2026-12-19T10:00:00.000Z"}]})");
  EXPECT_EQ(campaigns_table(list),
            "ID  NAME   STATE    MEMBERS  DONE  CREATED\n"
            "k1  sweep  running  15       4/15  2026-12-19T10:00:00.000Z\n");
}

}  // namespace
}  // namespace tube::client
