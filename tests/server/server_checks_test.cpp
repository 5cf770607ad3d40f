// What a real dem-server checks and tells before a run is queued (issue 17):
// an oedometer's sample run is checked at submit (item 4), quantities typed in the
// wrong unit are refused with the unit (item 7), POST /runs?dry_run=1 estimates the
// cost and queues nothing (item 7), and the history carries its units (item 6).
#include <gtest/gtest.h>

#include "server_util.hpp"

namespace tube::server_test {
namespace {

// The errors of a 422 at `pointer`, joined, or "" when there is none.
std::string messages_at(const json& problem, const std::string& pointer) {
  std::string out;
  if (!problem.is_object() || !problem.contains("errors")) return out;
  for (const auto& e : problem["errors"])
    if (e.value("pointer", "") == pointer) out += e.value("message", "") + "\n";
  return out;
}

TEST(server_checks, AnOedometersSampleRunIsCheckedAtSubmit) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  const std::string settled = submit(c, deposition_spec());
  json unsettled_spec = deposition_spec();
  unsettled_spec["deposition"]["max_time"] = 0.01;  // stopped while the shells fall
  const std::string unsettled = submit(c, unsettled_spec);
  const json st = wait_state(c, settled, {"succeeded", "failed"});
  ASSERT_EQ(st["state"], "succeeded");
  ASSERT_EQ(st["summary"]["at_rest"], true) << st["summary"].dump(2);
  const json u = wait_state(c, unsettled, {"succeeded", "failed"});
  ASSERT_EQ(u["state"], "succeeded");
  ASSERT_EQ(u["summary"]["at_rest"], false);

  // Another shell than the deposition's: 422 at the key, naming the run (it was
  // 201 and then exit 3 when the run started).
  json other_shell = oedometer_spec({{"run", settled}});
  other_shell["shell"] = {{"outer_radius", 0.009}};
  auto r = post_json(c, "/runs", other_shell);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  const std::string shell_msg = messages_at(body_json(r), "/shell/outer_radius");
  EXPECT_NE(shell_msg.find(settled), std::string::npos) << r->body;
  EXPECT_NE(shell_msg.find("0.0085"), std::string::npos) << r->body;

  // An unsettled sample: 422 at /oedometer/sample/run ...
  r = post_json(c, "/runs", oedometer_spec({{"run", unsettled}}));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  const std::string rest_msg = messages_at(body_json(r), "/oedometer/sample/run");
  EXPECT_NE(rest_msg.find(unsettled), std::string::npos) << r->body;
  EXPECT_NE(rest_msg.find("at_rest false"), std::string::npos) << r->body;
  EXPECT_NE(rest_msg.find("accept_unsettled"), std::string::npos) << r->body;
  // ... unless the spec accepts one: then the engine (which checks the file too)
  // compresses it.
  const std::string accepted = submit(c, oedometer_spec({{"run", unsettled}, {"accept_unsettled", true}}));
  const json a = wait_state(c, accepted, {"succeeded", "failed"});
  EXPECT_EQ(a["state"], "succeeded") << a.dump(2);
  EXPECT_EQ(a["spec"]["oedometer"]["sample"]["accept_unsettled"], true);
  // The settled one with its own shell is fine.
  const std::string fine = submit(c, oedometer_spec({{"run", settled}}));
  EXPECT_EQ(wait_state(c, fine, {"succeeded", "failed"})["state"], "succeeded");
  // Nothing else was queued.
  EXPECT_EQ(body_json(c.Get("/runs?kind=oedometer"))["runs"].size(), 2u);
}

// What only building the scene finds (`dem validate` at submit, engine_check.hpp)
// was a 201 and then a run failed with exit 3.
TEST(server_checks, WhatTheEngineFindsWhenItBuildsIsA422AtSubmit) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  const json sphere = {{"sphere", {{"radius", 0.01}}}};
  for (const auto& [spec, pointer, words] : std::vector<std::tuple<json, std::string, std::string>>{
           {{{"kind", "scene"},
             {"duration", 0.01},
             {"bodies", {{{"shape", sphere}, {"position", {0, 0, 0}}}, {{"shape", sphere}, {"position", {0.005, 0, 0}}}}}},
            "/bodies/1/position", "overlaps body 0"},
           {{{"kind", "deposition"}, {"deposition", {{"clusters", 2}, {"mould_diameter", 0.02}}}},
            "/deposition/mould_diameter", "no shell fits in the mould"},
           {{{"kind", "radial"}, {"time", {{"dt", 1e-3}, {"adaptive", false}}}}, "/time/dt", "above the stability estimate"},
       }) {
    auto r = post_json(c, "/runs", spec);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << spec.dump() << "\n" << r->body;
    EXPECT_NE(messages_at(body_json(r), pointer).find(words), std::string::npos) << r->body;
    // A dry run says the same.
    auto d = post_json(c, "/runs?dry_run=1", spec);
    EXPECT_EQ(d->status, 422) << d->body;
  }
  EXPECT_EQ(body_json(c.Get("/runs"))["runs"].size(), 0u);
  // A scene the engine builds: its body count is the one the estimate uses.
  const json ok = {{"kind", "scene"}, {"duration", 0.01}, {"bodies", {{{"shape", sphere}, {"position", {0, 0, 0}}}}},
                   {"shells", {{{"position", {0.1, 0, 0}}}}}};
  const json d = body_json(post_json(c, "/runs?dry_run=1", ok));
  EXPECT_EQ(d["bodies"], 13) << d.dump();
}

TEST(server_checks, UnitSlipsAreRefusedWithTheUnit) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  for (const auto& [spec, pointer, words] : std::vector<std::tuple<json, std::string, std::string>>{
           {{{"kind", "radial"}, {"shell", {{"outer_radius", 8.5}}}}, "/shell/outer_radius",
            "8.5 m is implausible for a shell radius: SI units, metres; plausible: 1e-07 to 1 m (did you mean 0.0085"},
           {{{"kind", "deposition"}, {"deposition", {{"mould_diameter", 50}}}}, "/deposition/mould_diameter",
            "did you mean 0.05"},
           {{{"kind", "radial"}, {"radial", {{"plate_velocity", 10}}}}, "/radial/plate_velocity",
            "10 m/s is implausible for a plate speed: SI units, metres per second"},
       }) {
    auto r = post_json(c, "/runs", spec);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << r->body;
    EXPECT_NE(messages_at(body_json(r), pointer).find(words), std::string::npos) << r->body;
  }
  EXPECT_EQ(body_json(c.Get("/runs"))["runs"].size(), 0u);
}

// A body nested 400k levels deep killed the whole server (stack overflow in the
// spec checks); now it is a 422 and the server goes on.
TEST(server_checks, ADeeplyNestedBodyIsA422NotACrash) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  const std::size_t depth = 400000;
  const std::string body = R"({"kind": "scene", "duration": 0.1, "x": )" + std::string(depth, '[') +
                           std::string(depth, ']') + "}";
  auto r = c.Post("/runs", body, "application/json");
  ASSERT_TRUE(r) << "no answer: the server died";
  EXPECT_EQ(r->status, 422) << r->body.substr(0, 300);
  EXPECT_NE(r->body.find("deeper than 64 levels"), std::string::npos) << r->body.substr(0, 300);
  auto h = c.Get("/health");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
}

TEST(server_checks, DryRunEstimatesTheCostAndQueuesNothing) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  // The empty form's oedometer: the paper's sample 6, 203 shells of 12 sectors,
  // deposited and compressed: over an hour by the reference machine's speed.
  auto r = post_json(c, "/runs?dry_run=1", {{"kind", "oedometer"}});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  json d = body_json(r);
  EXPECT_EQ(d["dry_run"], true);
  EXPECT_EQ(d["bodies"], 2436);
  EXPECT_EQ(d["spec"]["oedometer"]["max_strain"], 0.6);  // the resolved spec
  EXPECT_GT(d["estimate"]["wall_time_s"].get<double>(), 1800.0) << d.dump(2);
  EXPECT_LT(d["estimate"]["wall_time_s"].get<double>(), 6 * 3600.0) << d.dump(2);
  ASSERT_EQ(d["estimate"]["phases"].size(), 2u);
  EXPECT_NE(d["estimate"]["phases"][0]["basis"].get<std::string>().find("no succeeded deposition run"), std::string::npos);
  EXPECT_EQ(body_json(c.Get("/runs"))["runs"].size(), 0u);
  // The spec's checks apply: an invalid spec is a 422, a bad query a 400.
  r = post_json(c, "/runs?dry_run=1", {{"kind", "radial"}, {"contact", {{"kn", -1}}}});
  EXPECT_EQ(r->status, 422);
  r = post_json(c, "/runs?dry_run=yes", {{"kind", "radial"}});
  EXPECT_EQ(r->status, 400) << r->body;
  r = post_json(c, "/runs?dryrun=1", {{"kind", "radial"}});
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(body_json(c.Get("/runs"))["runs"].size(), 0u);
  // Once a radial run has succeeded, its speed is the basis.
  const std::string id = submit(c, radial_spec());
  ASSERT_EQ(wait_state(c, id, {"succeeded", "failed"})["state"], "succeeded");
  d = body_json(post_json(c, "/runs?dry_run=1", radial_spec()));
  EXPECT_EQ(d["bodies"], 12);
  EXPECT_NE(d["estimate"]["phases"][0]["basis"].get<std::string>().find("median of the last 1 succeeded radial run"),
            std::string::npos)
      << d.dump(2);
  EXPECT_GT(d["estimate"]["wall_time_s"].get<double>(), 0.0);
}

TEST(server_checks, HistoryCarriesItsUnits) {
  TempDir tmp;
  Server srv(tmp.path() / "data");
  auto c = srv.client();
  const std::string id = submit(c, radial_spec());
  ASSERT_EQ(wait_state(c, id, {"succeeded", "failed"})["state"], "succeeded");
  const std::string base = "/runs/" + id + "/history";
  auto csv = c.Get((base + "?format=csv&columns=step,time,plate_displacement,plate_force").c_str());
  ASSERT_TRUE(csv);
  EXPECT_EQ(csv->body.substr(0, csv->body.find('\n')), "step [-],time [s],plate_displacement [m],plate_force [N]");
  auto bare = c.Get((base + "?format=csv&columns=step,time&units=none").c_str());
  EXPECT_EQ(bare->body.substr(0, bare->body.find('\n')), "step,time");
  EXPECT_EQ(c.Get((base + "?format=csv&units=si").c_str())->status, 400);
  const json h = body_json(c.Get((base + "?columns=time,plate_force").c_str()));
  EXPECT_EQ(h["columns"], json({"time", "plate_force"}));
  EXPECT_EQ(h["units"], json({"s", "N"}));
  // The contract itself.
  const json q = body_json(c.Get("/quantities"));
  EXPECT_EQ(q["history"]["axial_stress"]["unit"], "Pa");
  EXPECT_EQ(q["summary"]["peak_force"]["unit"], "N");
  EXPECT_EQ(q["summary"]["dt"]["group"], "internal");
  // The run-kind table: a radial run's columns are its kind's, with the units above.
  const json kinds = body_json(c.Get("/run-kinds"));
  json radial;
  for (const json& k : kinds["run_kinds"])
    if (k["kind"] == "radial") radial = k;
  ASSERT_TRUE(radial.is_object()) << kinds.dump(2);
  EXPECT_EQ(radial["schema"], "/schemas/radial");
  EXPECT_EQ(radial["makes_sample"], false);
  json names = json::array();
  for (const json& col : radial["history_columns"]) names.push_back(col["name"]);
  EXPECT_EQ(names, body_json(c.Get(("/runs/" + id).c_str()))["history_columns"]);
  EXPECT_EQ(radial["history_columns"][8]["name"], "plate_force");
  EXPECT_EQ(radial["history_columns"][8]["unit"], "N");
  json all = json::array();
  for (const json& k : kinds["run_kinds"]) all.push_back(k["kind"]);
  EXPECT_EQ(all, body_json(c.Get("/service-info"))["run_kinds"]);
}

}  // namespace
}  // namespace tube::server_test
