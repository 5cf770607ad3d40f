// Campaigns through a real dem-server (issue 18): a 2 x 2 x 2-seed sweep of tiny
// depositions to success with its table, stats and history checked against the
// members' own summaries and histories, computed here independently; chained
// oedometers with one parent forced to fail; every validation error with its
// pointer; kill -9 and restart in the middle of a chained campaign, and with a parent
// failed by the restart; cancel and delete, of the campaign and of one member.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "server_util.hpp"

using namespace tube::server_test;

namespace {

// Two or three shells falling in a 4 cm mould for 0.2 s of simulated time: about a
// second each; random orientations, so that seeds give different packings.
json tiny_deposition() {
  json d = deposition_spec();
  d["deposition"]["orientations"] = "random";
  d["deposition"]["max_time"] = 0.2;
  return d;
}

// The tiny depositions stop at their max_time before they come to rest: their
// oedometers accept that (the campaign keeps accept_unsettled in each member's sample).
json then_oedometer() {
  return {{"kind", "oedometer"},
          {"threads", 1},
          {"oedometer", {{"plate_velocity", 0.5}, {"max_strain", 0.05}, {"sample", {{"accept_unsettled", true}}}}},
          {"output", {{"history_every", 2e-4}}}};
}

// The campaign's id (empty with a test failure when not 201).
std::string submit_campaign(httplib::Client& c, const json& body) {
  auto r = post_json(c, "/campaigns", body);
  EXPECT_TRUE(r);
  if (!r) return "";
  EXPECT_EQ(r->status, 201) << r->body;
  if (r->status != 201) return "";
  const json j = body_json(r);
  EXPECT_EQ(r->get_header_value("Location"), "/campaigns/" + j["id"].get<std::string>());
  return j["id"];
}

json get(httplib::Client& c, const std::string& path) { return body_json(c.Get(path.c_str())); }

// Polls GET /campaigns/{id} until every member has ended.
json wait_campaign(httplib::Client& c, const std::string& id, std::chrono::seconds timeout = 240s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  json k;
  while (std::chrono::steady_clock::now() < end) {
    k = get(c, "/campaigns/" + id);
    if (k.is_object() && k["finished"] == k["members_total"]) return k;
    std::this_thread::sleep_for(100ms);
  }
  ADD_FAILURE() << "campaign " << id << " did not end; last: " << k.dump(2);
  return k;
}

// mean, sample standard deviation, min, max: written out again, independently of the server.
struct Moments {
  std::size_t n = 0;
  double mean = 0, sd = 0, lo = 0, hi = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  m.n = v.size();
  if (v.empty()) return m;
  m.lo = m.hi = v[0];
  for (double x : v) {
    m.mean += x / static_cast<double>(v.size());
    m.lo = std::min(m.lo, x);
    m.hi = std::max(m.hi, x);
  }
  for (double x : v) m.sd += (x - m.mean) * (x - m.mean);
  m.sd = v.size() > 1 ? std::sqrt(m.sd / static_cast<double>(v.size() - 1)) : 0;
  return m;
}

void expect_close(const json& got, double want, const std::string& what) {
  ASSERT_TRUE(got.is_number()) << what << ": " << got.dump();
  EXPECT_NEAR(got.get<double>(), want, 1e-12 * std::max(1.0, std::abs(want))) << what;
}

// The wall-clock fields of a summary: they differ between any two runs.
bool wall_clock(const std::string& field) {
  return field == "wall_time_s" || field == "steps_per_second" || field == "active_contacts_per_second" ||
         field == "ns_per_active_contact_step";
}

// The first 422 error whose pointer is `pointer`, or null.
json error_at(const json& problem, const std::string& pointer) {
  if (problem.is_object() && problem["errors"].is_array())
    for (const auto& e : problem["errors"])
      if (e["pointer"] == pointer) return e;
  return nullptr;
}

}  // namespace

TEST(server_campaigns, SweepOfTinyDepositionsToSuccessWithTableStatsAndHistory) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--workers", "2", "--max-threads", "1"});
  auto c = srv.client();
  const json request = {{"name", "friction x shells"},
                        {"base", tiny_deposition()},
                        {"vary",
                         {{{"pointer", "/deposition/friction"}, {"values", {0.05, 0.3}}},
                          {{"pointer", "/deposition/clusters"}, {"values", {2, 3}}}}},
                        {"seeds", 2}};
  auto r = post_json(c, "/campaigns", request);
  ASSERT_EQ(r->status, 201) << r->body;
  const json made = body_json(r);
  const std::string id = made["id"];
  EXPECT_EQ(r->get_header_value("Location"), "/campaigns/" + id);
  EXPECT_EQ(made["members_total"], 8);
  EXPECT_EQ(made["parameters"], json({"/deposition/friction", "/deposition/clusters"}));
  EXPECT_EQ(made["seeds"], json({1, 2}));
  // The cartesian product, the last list fastest, the seeds innermost.
  ASSERT_EQ(made["members"].size(), 8u);
  for (std::size_t k = 0; k < 8; ++k) {
    const json& m = made["members"][k];
    EXPECT_EQ(m["point"]["/deposition/friction"], (k / 4 == 0 ? 0.05 : 0.3)) << k;
    EXPECT_EQ(m["point"]["/deposition/clusters"], (k / 2 % 2 == 0 ? 2 : 3)) << k;
    EXPECT_EQ(m["seed"], k % 2 + 1) << k;
    EXPECT_EQ(m["index"], k);
  }

  const json done = wait_campaign(c, id);
  EXPECT_EQ(done["state"], "succeeded") << done.dump(2);
  EXPECT_EQ(done["counts"]["succeeded"], 8);
  EXPECT_EQ(done["progress"], 1.0);

  // Members are ordinary runs: in /runs with their campaign, point and seed, and
  // their spec says so too.
  std::map<std::string, json> runs;
  for (const auto& m : done["members"]) {
    const json run = get(c, "/runs/" + m["id"].get<std::string>());
    ASSERT_EQ(run["state"], "succeeded") << run.dump(2);
    EXPECT_EQ(run["campaign"]["id"], id);
    EXPECT_EQ(run["campaign"]["point"], m["point"]);
    EXPECT_EQ(run["campaign"]["seed"], m["seed"]);
    EXPECT_EQ(run["spec"]["seed"], m["seed"]);
    EXPECT_EQ(run["spec"]["deposition"]["friction"], m["point"]["/deposition/friction"]);
    EXPECT_EQ(run["spec"]["deposition"]["clusters"], m["point"]["/deposition/clusters"]);
    EXPECT_EQ(run["summary"]["shells"], m["point"]["/deposition/clusters"]);
    runs[m["id"]] = run;
  }
  const json listed = get(c, "/runs?limit=100");
  EXPECT_EQ(listed["runs"].size(), 8u);
  for (const auto& run : listed["runs"]) EXPECT_EQ(run["campaign"]["id"], id);
  const json campaigns = get(c, "/campaigns");
  ASSERT_EQ(campaigns["campaigns"].size(), 1u);
  EXPECT_EQ(campaigns["campaigns"][0]["id"], id);
  EXPECT_EQ(campaigns["campaigns"][0]["counts"]["succeeded"], 8);

  // Stats: per parameter point, every numeric summary field over the two seeds.
  const json stats = get(c, "/campaigns/" + id + "/stats");
  ASSERT_EQ(stats["groups"].size(), 4u) << stats.dump(2);
  for (const auto& g : stats["groups"]) {
    EXPECT_EQ(g["stage"], "base");
    EXPECT_EQ(g["members"], 2);
    EXPECT_EQ(g["succeeded"], 2);
    EXPECT_EQ(g["failed"], 0);
    std::vector<const json*> mine;
    for (const auto& [rid, run] : runs)
      if (run["campaign"]["point"] == g["point"]) mine.push_back(&run);
    ASSERT_EQ(mine.size(), 2u) << g["point"].dump();
    std::size_t numeric = 0;
    for (const auto& [field, v] : (*mine[0])["summary"].items()) {
      if (!v.is_number()) continue;
      ++numeric;
      std::vector<double> xs;
      for (const json* run : mine) xs.push_back((*run)["summary"][field].get<double>());
      const Moments m = moments(xs);
      const json& s = g["fields"][field];
      ASSERT_TRUE(s.is_object()) << field;
      EXPECT_EQ(s["count"], 2) << field;
      expect_close(s["mean"], m.mean, field + " mean");
      expect_close(s["std"], m.sd, field + " std");
      expect_close(s["min"], m.lo, field + " min");
      expect_close(s["max"], m.hi, field + " max");
    }
    EXPECT_EQ(g["fields"].size(), numeric);
    EXPECT_GT(g["fields"]["number_density"]["std"].get<double>(), 0) << "two seeds, two packings";
  }

  // The table: one row per member, its point, seed and summary.
  const json table = get(c, "/campaigns/" + id + "/table");
  ASSERT_EQ(table["rows"].size(), 8u);
  std::map<std::string, std::size_t> col;
  for (std::size_t k = 0; k < table["columns"].size(); ++k) col[table["columns"][k]] = k;
  for (const char* name : {"id", "stage", "kind", "state", "seed", "/deposition/friction", "/deposition/clusters",
                           "number_density", "void_ratio", "steps"})
    ASSERT_TRUE(col.count(name)) << name << " in " << table["columns"].dump();
  for (const auto& row : table["rows"]) {
    const json& run = runs.at(row[col["id"]].get<std::string>());
    EXPECT_EQ(row[col["state"]], "succeeded");
    EXPECT_EQ(row[col["seed"]], run["spec"]["seed"]);
    EXPECT_EQ(row[col["/deposition/friction"]], run["spec"]["deposition"]["friction"]);
    EXPECT_EQ(row[col["number_density"]], run["summary"]["number_density"]);
    EXPECT_EQ(row[col["steps"]], run["summary"]["steps"]);
  }
  auto csv = c.Get(("/campaigns/" + id + "/table?format=csv&columns=id,/deposition/friction,seed,number_density").c_str());
  ASSERT_EQ(csv->status, 200);
  EXPECT_EQ(csv->get_header_value("Content-Type").substr(0, 8), "text/csv");
  std::istringstream lines(csv->body);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "id,/deposition/friction,seed,number_density");
  std::size_t n = 0;
  while (std::getline(lines, line)) {
    ++n;
    const std::string rid = line.substr(0, line.find(','));
    const json& run = runs.at(rid);
    const std::string nd = line.substr(line.rfind(',') + 1);
    EXPECT_EQ(std::stod(nd), run["summary"]["number_density"].get<double>()) << line;  // all the digits
  }
  EXPECT_EQ(n, 8u);
  auto bad = c.Get(("/campaigns/" + id + "/table?columns=id,nonsense").c_str());
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(bad->body.find("nonsense"), std::string::npos);

  // History: the members' packing height on one time grid, each member interpolated
  // here from its own rows, mean and standard deviation per grid point.
  const json hist = get(c, "/campaigns/" + id + "/history?column=packing_height&x=time&points=11");
  ASSERT_EQ(hist["x_values"].size(), 11u) << hist.dump();
  ASSERT_EQ(hist["groups"].size(), 4u);
  std::size_t checked = 0;
  std::map<std::string, json> rows_of;
  for (const auto& [rid, run] : runs) rows_of[rid] = get(c, "/runs/" + rid + "/history?columns=time,packing_height")["rows"];
  for (const auto& g : hist["groups"]) {
    ASSERT_EQ(g["members"].size(), 2u);
    for (std::size_t k = 0; k < 11; ++k) {
      const double x = hist["x_values"][k];
      std::vector<double> here;
      for (const auto& m : g["members"]) {
        const json& rows = rows_of.at(m["id"]);
        std::optional<double> want;
        for (std::size_t i = 0; i + 1 < rows.size(); ++i) {
          const double x0 = rows[i][0], x1 = rows[i + 1][0];
          if (x0 <= x && x <= x1) {
            const double y0 = rows[i][1], y1 = rows[i + 1][1];
            want = x1 > x0 ? y0 + (x - x0) / (x1 - x0) * (y1 - y0) : y0;
            break;
          }
        }
        if (want) {
          expect_close(m["values"][k], *want, "member value at x = " + std::to_string(x));
          here.push_back(*want);
        } else {
          EXPECT_TRUE(m["values"][k].is_null()) << "past the member's curve: no value, never extrapolated";
        }
      }
      EXPECT_EQ(g["count"][k], here.size());
      if (here.size() == 2) {
        const Moments mo = moments(here);
        expect_close(g["mean"][k], mo.mean, "mean");
        expect_close(g["std"][k], mo.sd, "std");
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 30u);
  EXPECT_EQ(c.Get(("/campaigns/" + id + "/history?column=axial_stress").c_str())->status, 400);
  EXPECT_EQ(c.Get(("/campaigns/" + id + "/history").c_str())->status, 400);
}

TEST(server_campaigns, ChainedOedometersWithOneParentForcedToFail) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--workers", "2", "--max-threads", "1"});
  auto c = srv.client();
  // A contact stiffness of 10 N/m lets the shells sink into the floor: that
  // deposition fails (overlap deeper than the rounding radius) within ~0.03 s.
  json base = tiny_deposition();
  base["deposition"]["orientations"] = "horizontal";
  base["deposition"]["max_time"] = 0.3;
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

TEST(server_campaigns, EveryValidationErrorNamesItsPointer) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--max-campaign-members", "12", "--max-queued-per-user", "10"});
  auto c = srv.client();
  const json dep = tiny_deposition();
  const json vary = {{{"pointer", "/deposition/friction"}, {"values", {0.05, 0.3}}}};
  struct Case {
    std::string what;
    json body;
    std::string pointer;
  };
  auto with = [&](json b, const std::string& key, const json& v) {
    b[key] = v;
    return b;
  };
  const json ok = {{"base", dep}, {"vary", vary}};
  json base_seed = dep;
  base_seed["seed"] = 7;
  json then_sample = then_oedometer();
  then_sample["oedometer"]["sample"] = {{"run", "0123456789abcdef0123456789abcdef"}};
  json then_bad = then_oedometer();
  then_bad["oedometer"]["max_strain"] = -1;
  json base_named = dep;
  base_named["name"] = 5;
  json base_bad = dep;
  base_bad["deposition"]["frictionn"] = 0.1;
  const std::vector<Case> cases = {
      {"not an object", json::array({1}), ""},
      {"an unknown key", with(ok, "sweep", 1), "/sweep"},
      {"no base", {{"vary", vary}}, "/base"},
      {"an unknown kind", {{"base", {{"kind", "triaxial"}}}}, "/base/kind"},
      {"vary not a list", with(ok, "vary", "friction"), "/vary"},
      {"an entry not an object", with(ok, "vary", json::array({1})), "/vary/0"},
      {"an unknown key in an entry", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", {1}}, {"step", 1}}}),
       "/vary/0/step"},
      {"a pointer to no property", with(ok, "vary", {{{"pointer", "/deposition/frictionn"}, {"values", {0.1}}}}),
       "/vary/0/pointer"},
      {"a pointer that is not one", with(ok, "vary", {{{"pointer", "deposition.friction"}, {"values", {0.1}}}}),
       "/vary/0/pointer"},
      {"the kind", with(ok, "vary", {{{"pointer", "/kind"}, {"values", {"radial"}}}}), "/vary/0/pointer"},
      {"no values", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", json::array()}}}),
       "/vary/0/values"},
      {"a value twice", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", {0.1, 0.2, 0.1}}}}),
       "/vary/0/values/2"},
      {"overlapping pointers",
       with(ok, "vary", {{{"pointer", "/deposition"}, {"values", {json::object()}}}, {{"pointer", "/deposition/friction"}, {"values", {0.1}}}}),
       "/vary/1/pointer"},
      {"seeds 0", with(ok, "seeds", 0), "/seeds"},
      {"a seed twice", with(ok, "seeds", {1, 2, 1}), "/seeds/2"},
      {"a negative seed", with(ok, "seeds", {-1}), "/seeds/0"},
      {"a seed in base as well", {{"base", base_seed}, {"seeds", 2}}, "/base/seed"},
      {"/seed varied as well as seeds", with(with(ok, "seeds", 2), "vary", {{{"pointer", "/seed"}, {"values", {1, 2}}}}),
       "/vary/0/pointer"},
      {"then of another kind", with(ok, "then", {{"kind", "radial"}}), "/then/kind"},
      {"then after a radial base", {{"base", radial_spec()}, {"then", then_oedometer()}}, "/base/kind"},
      {"then with its own sample", with(ok, "then", then_sample), "/then/oedometer/sample"},
      {"a member's value out of range", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", {0.1, -1}}}}),
       "/vary/0/values/1"},
      {"a bad key in base", {{"base", base_bad}, {"vary", vary}}, "/base/deposition"},
      {"a base name that is not text", {{"base", base_named}, {"vary", vary}}, "/base/name"},
      {"a bad value in then", with(ok, "then", then_bad), "/then/oedometer/max_strain"},
      {"too many members", with(with(ok, "seeds", 4), "vary", {{{"pointer", "/deposition/friction"}, {"values", {0.1, 0.2}}}, {{"pointer", "/deposition/clusters"}, {"values", {2, 3}}}}),
       "/vary"},
      {"more members than a user may queue", {{"base", dep}, {"seeds", 11}}, "/seeds"},
  };
  for (const Case& k : cases) {
    auto r = post_json(c, "/campaigns", k.body);
    ASSERT_TRUE(r) << k.what;
    EXPECT_EQ(r->status, 422) << k.what << ": " << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << k.what;
    const json p = body_json(r);
    bool found = false;
    for (const auto& e : p["errors"])
      if (e["pointer"].get<std::string>().rfind(k.pointer, 0) == 0 && (k.pointer != "" || e["pointer"] == "")) found = true;
    EXPECT_TRUE(found) << k.what << ": no error at " << k.pointer << " in " << p.dump(2);
  }
  // A member's error names its parameter point and the spec's own pointer.
  auto r = post_json(c, "/campaigns", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", {0.1, -1}}}}));
  const json e = error_at(body_json(r), "/vary/0/values/1");
  ASSERT_TRUE(e.is_object()) << r->body;
  EXPECT_EQ(e["spec_pointer"], "/deposition/friction");
  EXPECT_EQ(e["point"], json({{"/deposition/friction", -1}}));
  EXPECT_EQ(e["member"], 1);
  EXPECT_NE(e["message"].get<std::string>().find("deposition/friction=-1"), std::string::npos) << e.dump();
  // A bad entry is reported alone: the next one is not said to overlap it, and a long
  // list of repeated values is answered at once.
  r = post_json(c, "/campaigns", with(ok, "vary", {{{"pointer", "deposition"}, {"values", {1}}}, {{"pointer", "/deposition/friction"}, {"values", {0.1}}}}));
  EXPECT_TRUE(error_at(body_json(r), "/vary/0/pointer").is_object()) << r->body;
  EXPECT_TRUE(error_at(body_json(r), "/vary/1/pointer").is_null()) << r->body;
  json many = json::array();
  for (int k = 0; k < 20000; ++k) many.push_back(k % 2);
  r = post_json(c, "/campaigns", with(ok, "vary", {{{"pointer", "/deposition/friction"}, {"values", many}}}));
  EXPECT_EQ(r->status, 422);
  EXPECT_TRUE(error_at(body_json(r), "/vary/0/values/2").is_object());
  EXPECT_EQ(body_json(r)["errors"].size(), 100u) << "the first 100 of 19998 listed";
  // Bodies that are not campaigns at all.
  EXPECT_EQ(c.Post("/campaigns", "{\"base\": ", "application/json")->status, 400);
  EXPECT_EQ(c.Post("/campaigns", ok.dump(), "text/plain")->status, 415);
  // All or nothing: none of these queued a run.
  EXPECT_EQ(get(c, "/runs")["runs"].size(), 0u);
  EXPECT_EQ(get(c, "/campaigns")["campaigns"].size(), 0u);

  // The per-user limit against what is queued already: 429, and nothing stored.
  json slow = slow_radial_spec();
  const std::string first = submit_campaign(c, {{"base", slow}, {"vary", {{{"pointer", "/radial/plate_velocity"}, {"values", {0.002, 0.0021, 0.0022, 0.0023, 0.0024, 0.0025, 0.0026, 0.0027}}}}}});
  ASSERT_FALSE(first.empty());
  r = post_json(c, "/campaigns", {{"base", slow}, {"seeds", 3}});
  EXPECT_EQ(r->status, 429) << r->body;
  EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  EXPECT_EQ(get(c, "/runs?limit=100")["runs"].size(), 8u);
  EXPECT_EQ(get(c, "/campaigns")["campaigns"].size(), 1u);
  EXPECT_EQ(c.Post(("/campaigns/" + first + "/cancel").c_str())->status / 100, 2);
  // Unknown and malformed ids.
  EXPECT_EQ(c.Get("/campaigns/0123456789abcdef0123456789abcdef")->status, 404);
  EXPECT_EQ(c.Get("/campaigns/nonsense/stats")->status, 404);
}

TEST(server_campaigns, KillNineMidCampaignEveryMemberEndsOnceAndTheStatsAreTheSame) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  json base = tiny_deposition();
  base["deposition"]["orientations"] = "horizontal";
  base["deposition"]["max_time"] = 0.3;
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

TEST(server_campaigns, CancelAndDelete) {
  TempDir dir;
  Server srv(dir.path() / "data", {"--workers", "1"});
  auto c = srv.client();
  const std::string id = submit_campaign(c, {{"name", "to cancel"}, {"base", slow_radial_spec()}, {"seeds", 3}});
  ASSERT_FALSE(id.empty());
  json k = get(c, "/campaigns/" + id);
  const std::string first = k["members"][0]["id"];
  wait_state(c, first, {"running"});
  // A member canceled on its own, like any run: the others go on.
  const std::string last = k["members"][2]["id"];
  EXPECT_EQ(c.Post(("/runs/" + last + "/cancel").c_str())->status, 200);
  EXPECT_EQ(get(c, "/runs/" + first)["state"], "running");
  // Deleting an unfinished campaign is refused.
  EXPECT_EQ(c.Delete(("/campaigns/" + id).c_str())->status, 409);
  auto r = c.Post(("/campaigns/" + id + "/cancel").c_str());
  EXPECT_EQ(r->status, 202) << r->body;  // the running member is being stopped
  k = wait_campaign(c, id, 60s);
  EXPECT_EQ(k["state"], "canceled");
  EXPECT_TRUE(k["canceled_at"].is_string());
  EXPECT_EQ(k["counts"]["canceled"], 3);
  EXPECT_EQ(c.Post(("/campaigns/" + id + "/cancel").c_str())->status, 409);
  std::vector<std::string> members;
  for (const auto& m : k["members"]) members.push_back(m["id"]);
  EXPECT_TRUE(fs::exists(srv.data() / "runs" / first));
  // A member deleted on its own, like any run: the campaign has one member less.
  EXPECT_EQ(c.Delete(("/runs/" + last).c_str())->status, 204);
  EXPECT_EQ(get(c, "/campaigns/" + id)["members_total"], 2);
  r = c.Delete(("/campaigns/" + id).c_str());
  EXPECT_EQ(r->status, 204) << r->body;
  EXPECT_EQ(c.Get(("/campaigns/" + id).c_str())->status, 404);
  for (const auto& m : members) {
    EXPECT_EQ(c.Get(("/runs/" + m).c_str())->status, 404);
    EXPECT_FALSE(fs::exists(srv.data() / "runs" / m)) << "the member's files";
  }
  EXPECT_EQ(get(c, "/campaigns")["campaigns"].size(), 0u);
  EXPECT_EQ(c.Delete(("/campaigns/" + id).c_str())->status, 404);
}

TEST(server_campaigns, AParentFailedWhileTheServerWasDownFailsItsChildAfterTheRestart) {
  TempDir dir;
  const fs::path data = dir.path() / "data";
  const int port = free_port();
  json base = tiny_deposition();
  base["deposition"]["orientations"] = "horizontal";
  base["deposition"]["max_time"] = 0.3;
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
