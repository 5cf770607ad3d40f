// Chained campaigns through a real dem-server (issue 18): a second stage of oedometers
// on the first stage's depositions, with one parent forced to fail; kill -9 and restart
// in the middle of a chained campaign (every member ends once, the statistics are those
// of a campaign never interrupted), and a parent failed by the restart failing its child.
#include <gtest/gtest.h>

#include <map>

#include "campaign_util.hpp"

using namespace tube::server_test;

namespace {

// The wall-clock fields of a summary: they differ between any two runs.
bool wall_clock(const std::string& field) {
  return field == "wall_time_s" || field == "steps_per_second" || field == "active_contacts_per_second" ||
         field == "ns_per_active_contact_step";
}

}  // namespace

TEST(server_campaign_chains, ChainedOedometersWithOneParentForcedToFail) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--workers", "2", "--max-threads", "1"});
  auto c = srv.client();
  // A contact stiffness of 10 N/m lets the shells sink into the floor: that
  // deposition fails (overlap deeper than the rounding radius) within ~0.03 s.
  const json base = tiny_horizontal_deposition();
  const std::string id = submit_campaign(
      c, {{"base", base}, {"vary", {{{"pointer", "/contact/kn"}, {"values", {5.5e6, 10}}}}}, {"then", then_oedometer()}});
  ASSERT_FALSE(id.empty());
  const json done = wait_campaign(c, id);
  EXPECT_EQ(done["state"], "failed");
  EXPECT_EQ(done["counts"]["succeeded"], 2);
  EXPECT_EQ(done["counts"]["failed"], 2);
  ASSERT_EQ(done["members"].size(), 4u);
  std::map<std::string, json> by_id;
  for (const auto& m : done["members"]) by_id[m["id"]] = get(c, "/runs/" + m["id"].get<std::string>());
  for (const auto& m : done["members"]) {
    const json& run = by_id[m["id"]];
    if (m["stage"] == "base") continue;
    ASSERT_TRUE(m.contains("sample_run"));
    const json& parent = by_id[m["sample_run"]];
    EXPECT_EQ(run["kind"], "oedometer");
    EXPECT_EQ(run["spec"]["oedometer"]["sample"]["run"], m["sample_run"]);
    EXPECT_EQ(parent["campaign"]["point"], run["campaign"]["point"]);
    if (m["point"]["/contact/kn"] == 10) {
      EXPECT_EQ(parent["state"], "failed");
      EXPECT_EQ(run["state"], "failed");
      const std::string want = "sample run " + m["sample_run"].get<std::string>() + " failed: ";
      EXPECT_EQ(run["error"].get<std::string>().substr(0, want.size()), want) << run["error"];
      EXPECT_NE(run["error"].get<std::string>().find("overlap"), std::string::npos) << "the parent's reason";
      EXPECT_TRUE(run["started_at"].is_null()) << "it never started";
    } else {
      EXPECT_EQ(parent["state"], "succeeded");
      EXPECT_EQ(run["state"], "succeeded") << run.dump(2);
      // It started only after its parent had succeeded (RFC 3339 UTC: text order is time order).
      EXPECT_GE(run["started_at"].get<std::string>(), parent["finished_at"].get<std::string>());
      EXPECT_TRUE(run["summary"]["final_stress"].is_number()) << run["summary"].dump();
    }
  }
  // Stats: the failed point is counted apart, never averaged.
  const json stats = get(c, "/campaigns/" + id + "/stats");
  ASSERT_EQ(stats["groups"].size(), 4u);
  for (const auto& g : stats["groups"]) {
    const bool soft = g["point"]["/contact/kn"] == 10;
    EXPECT_EQ(g["succeeded"], soft ? 0 : 1) << g.dump();
    EXPECT_EQ(g["failed"], soft ? 1 : 0);
    EXPECT_EQ(g["fields"].empty(), soft);
    EXPECT_EQ(g["kind"], g["stage"] == "base" ? "deposition" : "oedometer");
    if (!soft && g["stage"] == "then") {
      EXPECT_EQ(g["fields"]["final_stress"]["count"], 1);
      EXPECT_TRUE(g["fields"]["final_stress"]["std"].is_null()) << "one value has no sample standard deviation";
    }
  }
  // The second stage's stress-strain curves (the default stage with `then`).
  const json hist = get(c, "/campaigns/" + id + "/history?column=axial_stress&x=axial_strain&points=21");
  EXPECT_EQ(hist["stage"], "then");
  ASSERT_EQ(hist["groups"].size(), 2u);
  for (const auto& g : hist["groups"]) {
    // Every point is listed; only the succeeded oedometer's has a curve.
    const bool soft = g["point"]["/contact/kn"] == 10;
    EXPECT_EQ(g["members"].size(), soft ? 0u : 1u);
    EXPECT_EQ(g["count"][10], soft ? 0 : 1);
    EXPECT_TRUE(g["std"][10].is_null());
  }
}

TEST(server_campaign_chains, KillNineMidCampaignEveryMemberEndsOnceAndTheStatsAreTheSame) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  const json base = tiny_horizontal_deposition();
  const json request = {{"base", base},
                        {"vary", {{{"pointer", "/deposition/friction"}, {"values", {0.05, 0.3}}}}},
                        {"seeds", {3}},
                        {"then", then_oedometer()}};
  std::string reference, killed;
  std::map<std::string, std::string> finished_before;  // member -> finished_at at the kill
  {
    Server srv(data, {"--workers", "1", "--max-threads", "1"}, port);
    auto c = srv.client();
    reference = submit_campaign(c, request);
    wait_campaign(c, reference);
    killed = submit_campaign(c, request);
    ASSERT_FALSE(killed.empty());
    // Kill the server once the first deposition has succeeded and its oedometer runs.
    json k;
    const auto end = std::chrono::steady_clock::now() + 120s;
    while (std::chrono::steady_clock::now() < end) {
      k = get(c, "/campaigns/" + killed);
      if (k["counts"]["succeeded"] >= 1 && k["counts"]["running"] == 1) break;
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_EQ(k["counts"]["running"], 1) << k.dump(2);
    for (const auto& m : k["members"])
      if (m["state"] == "succeeded") finished_before[m["id"]] = get(c, "/runs/" + m["id"].get<std::string>())["finished_at"];
    srv.kill9();
    std::this_thread::sleep_for(300ms);  // the child dies with the server (PR_SET_PDEATHSIG)
  }
  {
    Server srv(data, {"--workers", "1", "--max-threads", "1"}, port);
    auto c = srv.client();
    const json done = wait_campaign(c, killed);
    EXPECT_EQ(done["state"], "succeeded") << done.dump(2);
    EXPECT_EQ(done["counts"]["succeeded"], 4);
    for (const auto& m : done["members"]) {
      const std::string mid = m["id"];
      const json run = get(c, "/runs/" + mid);
      EXPECT_EQ(run["state"], "succeeded");
      const std::string log = c.Get(("/runs/" + mid + "/log").c_str())->body;
      std::size_t starts = 0;
      for (auto at = log.find("--- dem-server"); at != std::string::npos; at = log.find("--- dem-server", at + 1)) ++starts;
      if (finished_before.count(mid)) {
        // Ended before the kill: not touched again.
        EXPECT_EQ(run["finished_at"], finished_before[mid]);
        EXPECT_EQ(run["attempts"], 1);
        EXPECT_EQ(starts, 1u) << log;
      }
      if (m["stage"] == "then") {
        const json parent = get(c, "/runs/" + m["sample_run"].get<std::string>());
        EXPECT_GE(run["started_at"].get<std::string>(), parent["finished_at"].get<std::string>());
      }
    }
    EXPECT_FALSE(finished_before.empty());
    // The statistics are those of the uninterrupted campaign (wall-clock fields aside),
    // and so are the history row counts (no row stored twice).
    const json a = get(c, "/campaigns/" + reference + "/stats"), b = get(c, "/campaigns/" + killed + "/stats");
    ASSERT_EQ(a["groups"].size(), b["groups"].size());
    for (std::size_t g = 0; g < a["groups"].size(); ++g) {
      EXPECT_EQ(a["groups"][g]["point"], b["groups"][g]["point"]);
      EXPECT_EQ(a["groups"][g]["succeeded"], 1);
      std::size_t compared = 0;
      for (const auto& [field, s] : a["groups"][g]["fields"].items()) {
        if (wall_clock(field)) continue;
        EXPECT_EQ(s, b["groups"][g]["fields"][field]) << "group " << g << " " << field;
        ++compared;
      }
      EXPECT_GT(compared, 10u);
    }
    const json ra = get(c, "/campaigns/" + reference), rb = get(c, "/campaigns/" + killed);
    for (std::size_t k = 0; k < ra["members"].size(); ++k) {
      const auto ha = get(c, "/runs/" + ra["members"][k]["id"].get<std::string>() + "/history?columns=step");
      const auto hb = get(c, "/runs/" + rb["members"][k]["id"].get<std::string>() + "/history?columns=step");
      EXPECT_EQ(ha["rows"], hb["rows"]) << "member " << k;
    }
  }
}

TEST(server_campaign_chains, AParentFailedWhileTheServerWasDownFailsItsChildAfterTheRestart) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  const json base = tiny_horizontal_deposition();
  std::string id, parent, child;
  {
    // One start per run: the deposition interrupted by the kill is failed at the restart.
    Server srv(data, {"--max-attempts", "1"}, port);
    auto c = srv.client();
    id = submit_campaign(c, {{"base", base}, {"then", then_oedometer()}});
    ASSERT_FALSE(id.empty());
    const json k = get(c, "/campaigns/" + id);
    parent = k["members"][0]["id"];
    child = k["members"][1]["id"];
    wait_state(c, parent, {"running"});
    srv.kill9();
    std::this_thread::sleep_for(300ms);
  }
  Server srv(data, {"--max-attempts", "1"}, port);
  auto c = srv.client();
  const json p = wait_state(c, parent, {"failed", "succeeded"});
  ASSERT_EQ(p["state"], "failed") << p.dump(2);
  const json r = wait_state(c, child, {"failed", "succeeded", "canceled"}, 30s);
  EXPECT_EQ(r["state"], "failed");
  EXPECT_EQ(r["error"].get<std::string>().rfind("sample run " + parent + " failed: the run was interrupted", 0), 0u) << r["error"];
  EXPECT_EQ(get(c, "/campaigns/" + id)["state"], "failed");
}
