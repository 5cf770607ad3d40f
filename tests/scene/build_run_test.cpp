// The run-kind table (spec/run_kinds.hpp) is what the engine runs: every kind has a
// schema and a builder, every column it lists has a unit in schemas/quantities.json,
// and the driver build_run() makes for a kind writes exactly the table's columns.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "quantities.hpp"
#include "scene/build_run.hpp"
#include "spec/parse.hpp"
#include "spec/run_kinds.hpp"

namespace tube {
namespace {

using nlohmann::json;

TEST(RunKinds, TheTableIsTheEnginesKinds) {
  std::vector<std::string> names;
  for (const RunKindInfo& k : run_kind_table()) {
    names.push_back(k.name);
    EXPECT_EQ(&run_kind(k.id), &k);
    EXPECT_EQ(find_run_kind(k.name), &k);
    EXPECT_TRUE(is_kind(k.name, k.id));
    EXPECT_NO_THROW(schema_text(k.name)) << k.name;
  }
  EXPECT_EQ(names, run_kinds());  // alphabetical, every one available
  EXPECT_EQ(names, (std::vector<std::string>{"deposition", "oedometer", "radial", "scene"}));
  EXPECT_EQ(find_run_kind("triaxial"), nullptr);
  EXPECT_FALSE(makes_sample("triaxial"));
  EXPECT_TRUE(makes_sample("deposition"));
  EXPECT_TRUE(takes_sample("oedometer"));
  EXPECT_FALSE(makes_sample("oedometer"));
  EXPECT_FALSE(takes_sample("radial"));
}

TEST(RunKinds, EveryColumnHasAUnitAndAppearsOnce) {
  for (const RunKindInfo& k : run_kind_table()) {
    const std::vector<std::string> cols = history_columns(k.id);
    EXPECT_EQ(std::set<std::string>(cols.begin(), cols.end()).size(), cols.size()) << k.name;
    for (const std::string& c : cols) EXPECT_NO_THROW(history_unit(c)) << k.name << ": " << c;
    for (const std::string& p : k.column_patterns) {  // the pattern itself is in quantities.json
      const auto& patterns = quantities_history_patterns();
      EXPECT_TRUE(std::any_of(patterns.begin(), patterns.end(), [&](const Quantity& q) { return p == q.name; }))
          << k.name << ": " << p;
    }
  }
}

// The driver of each kind writes the table's columns, in the table's order, with
// the units of quantities.json. (An oedometer needs a deposited sample: its driver
// is checked through `dem run` in the sample tests; its columns are the table's
// by the same add_columns().)
TEST(BuildRun, TheDriverWritesTheTablesColumns) {
  const std::vector<std::pair<RunKind, json>> specs = {
      {RunKind::radial, {{"kind", "radial"}}},
      {RunKind::deposition, {{"kind", "deposition"}, {"deposition", {{"clusters", 2}, {"mould_diameter", 0.06}}}}},
      {RunKind::scene,
       {{"kind", "scene"},
        {"duration", 0.001},
        {"bodies", {{{"shape", {{"sphere", {{"radius", 0.01}}}}}, {"position", {0, 0, 0.02}}}}},
        {"walls", {{{"name", "floor"}, {"plane", {{"point", {0, 0, 0}}, {"normal", {0, 0, 1}}}}}}}}},
  };
  for (const auto& [kind, doc] : specs) {
    const RunSpec spec = parse_spec(doc);
    ASSERT_EQ(spec.kind, kind);
    ASSERT_TRUE(cheap_to_build(spec));
    std::ostringstream log;
    const BuiltRun run = build_run(spec, log);
    ASSERT_NE(run.driver, nullptr);
    std::vector<std::string> want = history_columns(kind);
    if (kind == RunKind::scene)
      for (const char* c : {"wall_floor_fx", "wall_floor_fy", "wall_floor_fz"}) want.emplace_back(c);
    EXPECT_EQ(run.driver->names(), want) << kind_name(kind);
    ASSERT_EQ(run.driver->units().size(), want.size());
    for (std::size_t k = 0; k < want.size(); ++k) EXPECT_EQ(run.driver->units()[k], history_unit(want[k]));
    EXPECT_EQ(run.driver->row(*run.scene.world).size(), want.size()) << kind_name(kind);
  }
}

TEST(BuildRun, AnInlineSampleIsNotCheapToBuild) {
  EXPECT_FALSE(cheap_to_build(parse_spec(json{{"kind", "oedometer"}})));
  EXPECT_TRUE(cheap_to_build(parse_spec(json{{"kind", "radial"}})));
}

}  // namespace
}  // namespace tube
