#include "run_kinds_json.hpp"

#include <nlohmann/json.hpp>

#include "quantities.hpp"
#include "spec/run_kinds.hpp"

namespace tube::server {

namespace {

nlohmann::json column(const std::string& name) {
  const Quantity* q = history_quantity(name);
  // run_kinds_test checks that every column of the table is in quantities.json.
  return {{"name", name},
          {"unit", q && q->unit ? nlohmann::json(q->unit) : nlohmann::json()},
          {"description", q ? q->description : ""}};
}

}  // namespace

const std::string& run_kinds_json() {
  static const std::string text = [] {
    nlohmann::json kinds = nlohmann::json::array();
    for (const RunKindInfo& k : run_kind_table()) {
      if (!k.available) continue;
      nlohmann::json cols = nlohmann::json::array(), patterns = nlohmann::json::array();
      for (const std::string& c : history_columns(k.id)) cols.push_back(column(c));
      for (const std::string& p : k.column_patterns) patterns.push_back(column(p));
      kinds.push_back({{"kind", k.name},
                       {"schema", "/schemas/" + k.name},
                       {"makes_sample", k.makes_sample},
                       {"takes_sample", k.takes_sample},
                       {"history_columns", cols},
                       {"history_column_patterns", patterns}});
    }
    return nlohmann::json{{"run_kinds", kinds}}.dump();
  }();
  return text;
}

}  // namespace tube::server
