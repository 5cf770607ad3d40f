#include "submit_checks.hpp"

#include <cstdio>

namespace tube::server {

using nlohmann::json;

namespace {

std::string text(const json& v) {
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v.get<double>());
    return buf;
  }
  return v.dump();
}

// Numbers compare as numbers (17 and 17.0 are the same length).
bool same(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) return a.get<double>() == b.get<double>();
  return a == b;
}

}  // namespace

json sample_run_issues(const RunSpec& spec, const std::string& sample_id, const json& sample_spec,
                       const json& sample_summary) {
  json issues = json::array();
  // The shells: the same geometry and density, key by key (the resolved specs have
  // every key of the group).
  const json mine = spec.resolved.value("shell", json::object());
  const json theirs = sample_spec.is_object() ? sample_spec.value("shell", json::object()) : json::object();
  if (mine.is_object() && theirs.is_object()) {
    for (const auto& [key, value] : theirs.items()) {
      const auto it = mine.find(key);
      if (it != mine.end() && same(*it, value)) continue;
      issues.push_back(
          {{"pointer", "/shell/" + key},
           {"message", "the sample, deposition run " + sample_id + ", was deposited with shell." + key + " = " +
                           text(value) + " (this spec: " + (it == mine.end() ? "none" : text(*it)) +
                           "): an oedometer compresses the sample's own shells, so give the deposition's shell "
                           "group " + theirs.dump()}});
    }
  }
  // A packing that never came to rest is no sample unless the spec takes one.
  if (sample_summary.is_object() && sample_summary.contains("at_rest") && sample_summary["at_rest"] == false &&
      !spec.oedometer.accept_unsettled) {
    std::string detail;
    const json dep = sample_spec.is_object() ? sample_spec.value("deposition", json::object()) : json::object();
    if (dep.is_object() && dep.contains("max_time")) detail += " = " + text(dep["max_time"]) + " s";
    std::string e;
    if (sample_summary.contains("void_ratio") && sample_summary["void_ratio"].is_number())
      e = ", void ratio " + text(sample_summary["void_ratio"]);
    issues.push_back(
        {{"pointer", "/oedometer/sample/run"},
         {"message", "deposition run " + sample_id + " stopped at its max_time" + detail +
                         " without coming to rest (its summary: at_rest false" + e +
                         "): its packing is not settled. Deposit again with a longer deposition.max_time, or give "
                         "\"accept_unsettled\": true in /oedometer/sample to compress it anyway"}});
  }
  return issues;
}

}  // namespace tube::server
