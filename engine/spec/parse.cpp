#include "spec/parse.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>

#include "spec/parse_steps.hpp"
#include "spec/run_kinds.hpp"
#include "spec/schema_store.hpp"
#include "spec/schema_validate.hpp"

namespace tube {

namespace {

using nlohmann::json;
using spec_detail::fail;
using spec_detail::kPresets;

std::string join_kinds(bool available_only) {
  std::string out;
  for (const RunKindInfo& k : run_kind_table()) {
    if (available_only && !k.available) continue;
    if (!out.empty()) out += ", ";
    out += k.name;
  }
  return out;
}

// ---------------------------------------------------------------------------
// Step 2a: the kind decides which schema applies, so it is checked on its own
// first; without a usable kind nothing else can be said about the document.

std::string checked_kind(const json& doc) {
  if (!doc.is_object()) {
    fail("", "a run spec must be a JSON object, e.g. {\"kind\": \"scene\", ...}");
  }
  const auto it = doc.find("kind");
  if (it == doc.end()) {
    fail("/kind", "required key 'kind' is missing (one of " + join_kinds(false) + ")");
  }
  if (!it->is_string()) {
    fail("/kind", "must be a string, one of " + join_kinds(false));
  }
  const std::string kind = it->get<std::string>();
  if (const RunKindInfo* k = find_run_kind(kind)) {
    if (!k->available) {
      fail("/kind", "kind '" + kind + "' is not available yet in this engine version (available: " +
                        join_kinds(true) + ")");
    }
    return kind;
  }
  fail("/kind", "unknown kind '" + kind + "' (known kinds: " + join_kinds(false) + ")");
}

// Pointers compare token by token, array indices numerically, so issues come out
// in the order of the document ("/bodies/2" before "/bodies/10").
bool pointer_less(const std::string& a, const std::string& b) {
  const auto split = [](const std::string& p) {
    std::vector<std::string> out;
    std::size_t start = 1;
    while (start <= p.size()) {
      const auto slash = p.find('/', start);
      const auto end = slash == std::string::npos ? p.size() : slash;
      out.push_back(p.substr(start, end - start));
      start = end + 1;
    }
    return out;
  };
  const auto is_index = [](const std::string& t) {
    return !t.empty() && t.size() < 18 && t.find_first_not_of("0123456789") == std::string::npos;
  };
  const auto ta = split(a);
  const auto tb = split(b);
  for (std::size_t i = 0; i < ta.size() && i < tb.size(); ++i) {
    if (ta[i] == tb[i]) continue;
    if (is_index(ta[i]) && is_index(tb[i])) return std::stoll(ta[i]) < std::stoll(tb[i]);
    return ta[i] < tb[i];
  }
  return ta.size() < tb.size();
}

}  // namespace

RunSpec parse_spec(const std::string& json_text) { return parse_spec(spec_detail::parse_json_text(json_text)); }

RunSpec parse_spec(const char* json_text) { return parse_spec(std::string(json_text)); }

RunSpec parse_spec(const json& doc) {
  spec_detail::check_depth(doc);
  const std::string kind = checked_kind(doc);
  const spec_detail::KindSchema& schema = *spec_detail::find_kind_schema(kind);

  // Defaults first, then validation of the completed document: what is validated
  // is exactly what runs, defaults included.
  json resolved = doc;
  spec_detail::apply_defaults(schema.doc, schema.doc, resolved);
  // A preset's values replace the defaults of the keys it sets, so the
  // resolved spec (what `dem validate` prints and result.h5 stores) says what runs.
  for (const char* at : {"/deposition", "/oedometer/sample/deposition"}) {
    const json::json_pointer ptr(at);
    if (!resolved.contains(ptr) || !resolved.at(ptr).is_object()) continue;
    json& g = resolved.at(ptr);
    const auto it = g.find("preset");
    if (it == g.end() || !it->is_number_integer()) continue;
    const int p = it->get<int>();
    if (p < 1 || p > 6) continue;
    const json::json_pointer c = ptr / "clusters", m = ptr / "mould_diameter";
    if (!doc.contains(c)) g["clusters"] = kPresets[p - 1].second;
    if (!doc.contains(m)) g["mould_diameter"] = kPresets[p - 1].first;
  }
  // The deposition's wall friction defaults to its shell friction (one friction
  // coefficient for the whole deposition, paper section 3.1): filled in here so
  // that the resolved spec says what runs.
  for (const char* at : {"/deposition", "/oedometer/sample/deposition"}) {
    const json::json_pointer ptr(at);
    if (!resolved.contains(ptr) || !resolved.at(ptr).is_object()) continue;
    json& g = resolved.at(ptr);
    if (!g.contains("wall_friction") && g.contains("friction")) g["wall_friction"] = g["friction"];
  }

  std::vector<SpecIssue> issues;
  std::vector<std::string> tokens;
  spec_detail::find_unrepresentable(doc, tokens, issues);
  std::set<std::string> unrepresentable;
  for (const SpecIssue& issue : issues) unrepresentable.insert(issue.pointer);
  for (SpecIssue& issue : spec_detail::validate_against_schema(kind, resolved)) {
    // "-inf must be > 0" adds nothing to "must be a finite number".
    if (!unrepresentable.count(issue.pointer)) issues.push_back(std::move(issue));
  }
  spec_detail::check_semantics(resolved, doc, issues);

  if (!issues.empty()) {
    std::stable_sort(issues.begin(), issues.end(), [](const SpecIssue& a, const SpecIssue& b) {
      return pointer_less(a.pointer, b.pointer);
    });
    throw SpecError(std::move(issues));
  }

  json& output = resolved["output"];
  if (!output.contains("history_every")) output["history_every"] = spec_detail::default_history_every(resolved);

  RunSpec spec = spec_detail::fill_run_spec(resolved);
  spec.resolved = std::move(resolved);
  spec.given = doc;
  return spec;
}

const std::string& schema_text(const std::string& kind) {
  const spec_detail::KindSchema* schema = spec_detail::find_kind_schema(kind);
  if (schema == nullptr) {
    throw std::out_of_range("no schema for run kind '" + kind + "' (available: " +
                            join_kinds(true) + ")");
  }
  return schema->text;
}

std::vector<std::string> run_kinds() {
  std::vector<std::string> out;
  for (const RunKindInfo& k : run_kind_table()) {
    if (k.available) out.emplace_back(k.name);
  }
  return out;
}

json issues_to_json(const std::vector<SpecIssue>& issues) {
  json out = json::array();
  for (const SpecIssue& issue : issues) {
    out.push_back({{"pointer", issue.pointer}, {"message", issue.message}});
  }
  return out;
}

}  // namespace tube
