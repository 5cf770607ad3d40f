// The example specs in schemas/examples/ behave as documented (valid ones parse,
// invalid ones report their problem), and the served schemas describe and close
// every property (engine/spec/parse.hpp, schema_text()).
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <set>
#include <string>

#include "spec/parse.hpp"
#include "spec_test_util.hpp"

namespace tube {
namespace {

using nlohmann::json;
using namespace spec_test;

// --- examples --------------------------------------------------------------------

struct Expected {
  const char* file;
  const char* pointer;
  const char* words;
};

const Expected kInvalidExamples[] = {
    {"invalid_unknown_key.json", "/bodies/0/colour", "unknown key 'colour'"},
    {"invalid_negative_stiffness.json", "/contact/kn", "must be > 0"},
    {"invalid_zero_radius.json", "/bodies/0/shape/sphere/radius", "must be > 0"},
    {"invalid_nonunit_quaternion.json", "/bodies/1/orientation", "unit quaternion"},
    {"invalid_unknown_shape.json", "/bodies/0/shape", "exactly one of sphere, box"},
    {"invalid_missing_position.json", "/bodies/0/position", "required key 'position'"},
    {"invalid_duplicate_wall.json", "/walls/1/name", "duplicate wall name 'floor'"},
    {"invalid_bad_json.json", "", "line 5"},
};

TEST(SpecExamples, ValidExamplesParse) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kExamples)) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".json" || name.rfind("invalid_", 0) == 0) continue;
    ++count;
    try {
      parse_spec(read_file(entry.path()));
    } catch (const SpecError& e) {
      ADD_FAILURE() << name << ": " << e.what();
    }
  }
  EXPECT_GE(count, 3);
}


TEST(SpecExamples, InvalidExamplesReportTheirProblem) {
  std::set<std::string> listed;
  for (const Expected& x : kInvalidExamples) {
    listed.insert(x.file);
    const auto e = error_of(read_file(kExamples / x.file));
    EXPECT_TRUE(has_issue(e, x.pointer, x.words)) << x.file << ": " << dump(e);
    if (e) {
      EXPECT_EQ(e->syntax(), std::string(x.file) == "invalid_bad_json.json") << x.file;
    }
  }
  // A new invalid example must say here what it is expected to report.
  for (const auto& entry : std::filesystem::directory_iterator(kExamples)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("invalid_", 0) == 0) {
      EXPECT_TRUE(listed.count(name)) << name << " not in the table";
    }
  }
}

// --- schemas ---------------------------------------------------------------------

TEST(SpecSchemas, KindsAndServedSchemas) {
  EXPECT_EQ(run_kinds(), (std::vector<std::string>{"deposition", "oedometer", "radial", "scene"}));
  const json schema = json::parse(schema_text("scene"));
  EXPECT_EQ(schema["$schema"], "http://json-schema.org/draft-07/schema#");
  EXPECT_EQ(schema["properties"]["kind"]["const"], "scene");
  EXPECT_TRUE(schema["definitions"].contains("contact"));  // shared defs inlined
  EXPECT_EQ(schema_text("scene").find("defs.schema.json"), std::string::npos);
  EXPECT_EQ(json::parse(schema_text("oedometer"))["properties"]["kind"]["const"], "oedometer");
  EXPECT_THROW(schema_text("nope"), std::out_of_range);
}

// Every property is described (with its unit) and every object rejects unknown keys.
void check_schema_node(const json& node, const std::string& where) {
  if (!node.is_object()) return;
  if (node.contains("properties")) {
    EXPECT_EQ(node.value("additionalProperties", true), false) << where;
    for (const auto& [key, prop] : node["properties"].items()) {
      EXPECT_TRUE(prop.contains("description") || prop.contains("$ref")) << where << "/" << key;
    }
  }
  for (const auto& [key, child] : node.items()) {
    if (child.is_object()) check_schema_node(child, where + "/" + key);
    if (child.is_array()) {
      for (std::size_t i = 0; i < child.size(); ++i) {
        check_schema_node(child[i], where + "/" + key + "/" + std::to_string(i));
      }
    }
  }
}

TEST(SpecSchemas, EveryPropertyDescribedAndClosed) {
  for (const std::string& kind : run_kinds()) {
    const json schema = json::parse(schema_text(kind));
    check_schema_node(schema, "");
    // A property that is only a $ref takes its description from the definition.
    for (const auto& [name, def] : schema["definitions"].items()) {
      EXPECT_TRUE(def.contains("description")) << "definitions/" << name;
    }
  }
}

}  // namespace
}  // namespace tube
