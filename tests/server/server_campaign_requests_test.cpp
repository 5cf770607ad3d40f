// What a campaign request and a campaign query may not be, through a real dem-server
// (issue 18): every validation error of a request names its pointer; an empty name in
// a columns list is refused by the campaign table and the run history alike.
#include <gtest/gtest.h>

#include "campaign_util.hpp"

using namespace tube::server_test;

TEST(server_campaign_requests, EveryValidationErrorNamesItsPointer) {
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

// A columns list with an empty name is a 400 that names the parameter, on a campaign's
// table and on a run's history alike. (The two routes once split the list apart in two
// ways: the table dropped a trailing comma and answered 200, the history refused the
// same list as asking for an unknown column "".)
TEST(server_campaign_requests, AnEmptyNameInAColumnsListIsA400NamingTheParameter) {
  TempDir dir;
  Server srv(dir.path() / "data");
  auto c = srv.client();
  const std::string id = submit_campaign(c, {{"base", tiny_deposition()}});
  ASSERT_FALSE(id.empty());
  const std::string run = get(c, "/campaigns/" + id)["members"][0]["id"];
  struct Route {
    std::string path, a, b;  // two of its column names
  };
  const Route routes[] = {{"/campaigns/" + id + "/table", "id", "state"},  //
                          {"/runs/" + run + "/history", "step", "time"}};
  for (const Route& r : routes) {
    SCOPED_TRACE(r.path);
    for (const std::string& list : {r.a + ",," + r.b, r.a + ",", "," + r.a, std::string(",")}) {
      SCOPED_TRACE(list);
      auto res = c.Get((r.path + "?columns=" + list).c_str());
      ASSERT_TRUE(res);
      EXPECT_EQ(res->status, 400) << res->body;
      EXPECT_EQ(res->get_header_value("Content-Type"), "application/problem+json");
      const std::string detail = body_json(res)["detail"];
      EXPECT_NE(detail.find("columns='" + list + "' has an empty name"), std::string::npos) << detail;
    }
    // The lists without a hole, and no list (every column), are answered.
    auto both = c.Get((r.path + "?columns=" + r.a + "," + r.b).c_str());
    ASSERT_TRUE(both);
    EXPECT_EQ(both->status, 200) << both->body;
    EXPECT_EQ(body_json(both)["columns"], json({r.a, r.b}));
    auto all = c.Get((r.path + "?columns=").c_str());
    ASSERT_TRUE(all);
    EXPECT_EQ(all->status, 200) << all->body;
  }
  c.Post(("/campaigns/" + id + "/cancel").c_str());
}
