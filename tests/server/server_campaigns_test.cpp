// Campaigns through a real dem-server (issue 18): a 2 x 2 x 2-seed sweep of tiny
// depositions to success with its table, stats and history checked against the
// members' own summaries and histories, computed here independently; cancel and
// delete, of the campaign and of one member.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <sstream>

#include "campaign_util.hpp"

using namespace tube::server_test;

namespace {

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
