// GCC 12 at -O3 reports a false -Wrestrict inside std::string::replace as inlined
// into valijson's JSON-pointer code (internal/json_pointer.hpp); the warning is
// attributed to libstdc++'s char_traits.h, so it is silenced for this file, before
// any header, rather than around the valijson includes.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wrestrict"
#endif

#include "spec/schema_validate.hpp"

#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>

#include <valijson/adapters/nlohmann_json_adapter.hpp>
#include <valijson/schema.hpp>
#include <valijson/schema_parser.hpp>
#include <valijson/validation_results.hpp>
#include <valijson/validator.hpp>

#include "spec/run_kinds.hpp"
#include "spec/schema_store.hpp"

namespace tube::spec_detail {

namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------
// Compiled schemas: parsed once per kind, then only read (valijson's validation
// does not modify a Schema, so concurrent parse_spec() calls are fine; each call
// has its own Validator, which holds the regex cache).

const valijson::Schema& compiled_schema(const std::string& kind) {
  using Map = std::map<std::string, std::unique_ptr<valijson::Schema>>;
  static const Map compiled = [] {
    Map out;
    for (const RunKindInfo& k : run_kind_table()) {
      const KindSchema* ks = find_kind_schema(k.name);
      if (ks == nullptr) continue;
      auto schema = std::make_unique<valijson::Schema>();
      valijson::SchemaParser parser(valijson::SchemaParser::kDraft7);
      valijson::adapters::NlohmannJsonAdapter adapter(ks->doc);
      try {
        parser.populateSchema(adapter, *schema);
      } catch (const std::exception& e) {
        throw std::logic_error("schema of kind '" + k.name +
                               "' cannot be compiled: " + e.what());
      }
      out.emplace(k.name, std::move(schema));
    }
    return out;
  }();
  return *compiled.at(kind);
}

// ---------------------------------------------------------------------------
// Describing what the schema expects, in words.

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.rfind(prefix, 0) == 0;
}

std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += sep;
    out += parts[i];
  }
  return out;
}

// A value as the user wrote it, shortened: messages quote what they got.
std::string quote(const json& value) {
  std::string text;
  if (value.is_number_float()) {
    // dump() writes -5.5e6 as "-5500000.0"; %g reads like what people type.
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", value.get<double>());
    text = buf;
  } else {
    // A document built in C++ may hold invalid UTF-8: never let quoting it throw.
    text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  }
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

std::string with_article(const std::string& phrase) {
  const bool vowel = !phrase.empty() && std::string("aeiou").find(phrase[0]) != std::string::npos;
  return (vowel ? "an " : "a ") + phrase;
}

// "positive", "non-negative" or "" for a number/integer node.
std::string sign_qualifier(const json& node) {
  if (node.contains("exclusiveMinimum") && node["exclusiveMinimum"] == 0) return "positive ";
  if (node.contains("minimum") && node["minimum"] == 0) return "non-negative ";
  return "";
}

// What a value of `node` is, as a noun phrase: "a number", "an array of 3 numbers",
// "arrays of at least 3 non-negative integers" (plural for array items).
std::string noun(const json& root, const json& node, bool plural) {
  const auto art = [plural](const std::string& singular, const std::string& many) {
    return plural ? many : with_article(singular);
  };
  const std::string type = node.value("type", "");
  if (type == "number" || type == "integer") {
    const std::string q = sign_qualifier(node);
    return art(q + type, q + type + "s");
  }
  if (type == "string") return art("string", "strings");
  if (type == "boolean") return plural ? "booleans" : "true or false";
  if (type == "object") return art("object", "objects");
  if (type == "array") {
    std::string count;
    const auto lo = node.find("minItems");
    const auto hi = node.find("maxItems");
    if (lo != node.end() && hi != node.end() && *lo == *hi) {
      count = lo->dump() + " ";
    } else if (lo != node.end() && *lo != 0) {
      count = "at least " + lo->dump() + " ";
    }
    std::string of;
    if (const auto items = node.find("items"); items != node.end() && items->is_object()) {
      of = " of " + count + noun(root, resolve_ref(root, *items), true);
    } else if (!count.empty()) {
      of = " of " + count + "items";
    }
    return art("array" + of, "arrays" + of);
  }
  return art("value", "values");
}

std::string expected(const json& root, const json& node) {
  if (const auto c = node.find("const"); c != node.end()) return "must be " + c->dump();
  if (const auto e = node.find("enum"); e != node.end() && e->is_array()) {
    std::vector<std::string> values;
    for (const json& v : *e) values.push_back(v.dump());
    return "must be one of " + join(values, ", ");
  }
  return "must be " + noun(root, node, false);
}

// The keys of a "one of these keys" choice: a oneOf whose branches each only
// require one key (how the schemas say "exactly one of sphere, box, ...").
std::optional<std::vector<std::string>> key_choice(const json& node) {
  const auto one_of = node.find("oneOf");
  if (one_of == node.end() || !one_of->is_array()) return std::nullopt;
  std::vector<std::string> keys;
  for (const json& branch : *one_of) {
    if (!branch.is_object() || branch.size() != 1 || !branch.contains("required") ||
        branch["required"].size() != 1 || !branch["required"][0].is_string()) {
      return std::nullopt;
    }
    keys.push_back(branch["required"][0].get<std::string>());
  }
  return keys;
}

// The alternatives of a "one of these values" choice: a oneOf whose branches each
// describe a value (const, enum or type), as noun phrases ("one of \"a\", \"b\"",
// "a number"); radial.orientation is a name or a number of degrees.
std::optional<std::vector<std::string>> value_choice(const json& root, const json& node) {
  const auto one_of = node.find("oneOf");
  if (one_of == node.end() || !one_of->is_array() || key_choice(node)) return std::nullopt;
  std::vector<std::string> forms;
  for (const json& b : *one_of) {
    const json& branch = resolve_ref(root, b);
    if (!branch.is_object() ||
        !(branch.contains("const") || branch.contains("enum") || branch.contains("type"))) {
      return std::nullopt;
    }
    forms.push_back(expected(root, branch).substr(std::string("must be ").size()));
  }
  return forms;
}

// "a", "a or b", "a, b or c".
std::string join_or(const std::vector<std::string>& parts) {
  if (parts.size() < 2) return join(parts, "");
  return join(std::vector<std::string>(parts.begin(), parts.end() - 1), ", ") + " or " +
         parts.back();
}

bool is_required(const json& node, const std::string& key) {
  const auto req = node.find("required");
  if (req == node.end() || !req->is_array()) return false;
  for (const json& k : *req) {
    if (k == key) return true;
  }
  return false;
}

// The text between the first and the last single quote of a valijson message
// (the key name in "Missing required property 'radius'.").
std::string quoted_name(const std::string& description) {
  const auto a = description.find('\'');
  const auto b = description.rfind('\'');
  if (a == std::string::npos || b == a) return "";
  return description.substr(a + 1, b - a - 1);
}

// ---------------------------------------------------------------------------
// Plausibility bounds (issue 17, item 7). A number node with "x-unit" (its SI
// unit, "-" when dimensionless) and "x-quantity" (what it is, "a shell radius")
// takes its non-zero `minimum` and `maximum` as the plausible range of that
// quantity: generous enough for every research use, tight enough to catch a value
// typed in another unit (8.5 for a shell radius of 8.5 mm). A bound of 0 is a
// sign, not a plausibility bound, and keeps the plain "must be >= 0".

struct UnitInfo {
  const char* unit;
  const char* name;  // "metres"
  // Units a value is often typed in by mistake, with what they are in the SI unit.
  std::vector<std::pair<double, const char*>> slips;
};

const UnitInfo* unit_info(const std::string& unit) {
  static const std::vector<UnitInfo> units = {
      {"m", "metres", {{1e-3, "millimetres"}, {1e-2, "centimetres"}}},
      {"m/s", "metres per second", {{1e-3, "mm/s"}, {1e-2, "cm/s"}}},
      {"kg/m^3", "kilograms per cubic metre", {{1e3, "g/cm^3"}}},
      {"Pa", "pascals", {{1e3, "kPa"}, {1e6, "MPa"}}},
      {"N/m", "newtons per metre", {{1e3, "N/mm"}, {1e6, "MN/m"}}},
      {"N", "newtons", {{1e3, "kN"}}},
      {"s", "seconds", {{1e-3, "milliseconds"}}},
      {"-", "dimensionless", {{1e-2, "per cent"}}},
  };
  for (const UnitInfo& u : units)
    if (unit == u.unit) return &u;
  return nullptr;
}

std::string number_text(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// "8.5 m is implausible for a shell radius: SI units, metres; plausible: 1e-06 to
// 1 m (did you mean 0.0085, i.e. 8.5 millimetres?)", or nullopt when `node` has
// no plausibility annotation or the failing bound is a sign bound.
std::optional<std::string> implausible(const json& node, const char* keyword, const json* value) {
  const auto unit = node.find("x-unit");
  const auto quantity = node.find("x-quantity");
  const auto bound = node.find(keyword);
  if (unit == node.end() || !unit->is_string() || quantity == node.end() || !quantity->is_string() ||
      bound == node.end() || !bound->is_number() || bound->get<double>() == 0 || !value ||
      !value->is_number()) {
    return std::nullopt;
  }
  const std::string u = unit->get<std::string>();
  const UnitInfo* info = unit_info(u);
  const double x = value->get<double>();
  const auto lo = node.find("minimum"), hi = node.find("maximum");
  const auto inside = [&](double v) {
    return (lo == node.end() || v >= lo->get<double>()) && (hi == node.end() || v <= hi->get<double>()) &&
           !(node.contains("exclusiveMinimum") && v <= node["exclusiveMinimum"].get<double>());
  };
  const std::string sym = u == "-" ? "" : " " + u;
  std::string msg = number_text(x) + sym + " is implausible for " + quantity->get<std::string>() + ": ";
  msg += u == "-" ? std::string("a dimensionless number") : "SI units, " + std::string(info ? info->name : u.c_str());
  msg += "; plausible: ";
  if (lo != node.end() && hi != node.end()) {
    msg += number_text(lo->get<double>()) + " to " + number_text(hi->get<double>()) + sym;
  } else if (hi != node.end()) {
    msg += "at most " + number_text(hi->get<double>()) + sym;
  } else {
    msg += "at least " + number_text(lo->get<double>()) + sym;
  }
  if (info) {
    for (const auto& [factor, name] : info->slips) {
      const double v = x * factor;
      if (!inside(v)) continue;
      msg += " (did you mean " + number_text(v) + ", i.e. " + number_text(x) + " " + name + "?)";
      break;
    }
  }
  return msg;
}

// ---------------------------------------------------------------------------
// Translation of one valijson error.

class Translator {
 public:
  Translator(const json& root, const json& doc) : root_(root), doc_(doc) {}

  void add(const std::vector<std::string>& context, const std::string& description) {
    // valijson's context: "<root>", then "[key]" or "[index]" per level.
    std::vector<std::string> tokens;
    for (std::size_t i = 1; i < context.size(); ++i) {
      const std::string& c = context[i];
      tokens.push_back(c.size() >= 2 && c.front() == '[' && c.back() == ']'
                           ? c.substr(1, c.size() - 2)
                           : c);
    }
    translate(tokens, description);
  }

  std::vector<SpecIssue> take() { return std::move(issues_); }

 private:
  void push(const std::vector<std::string>& tokens, std::string message) {
    std::string pointer = json_pointer(tokens);
    if (seen_.insert({pointer, message}).second) {
      issues_.push_back({std::move(pointer), std::move(message)});
    }
  }

  const json* value_at(const std::vector<std::string>& tokens) const {
    const json::json_pointer ptr(json_pointer(tokens));
    return doc_.contains(ptr) ? &doc_.at(ptr) : nullptr;
  }

  std::string got(const std::vector<std::string>& tokens) const {
    const json* v = value_at(tokens);
    return v ? " (got " + quote(*v) + ")" : "";
  }

  void translate(const std::vector<std::string>& tokens, const std::string& d) {
    const json* node = schema_node_at(root_, tokens);

    // Summaries of a failing parent: its children are reported themselves.
    if (starts_with(d, "Failed to validate against schema associated with property") ||
        starts_with(d, "Failed to validate item #") ||
        starts_with(d, "Failed to validate against additional properties schema") ||
        starts_with(d, "Failed to validate against child schema #") ||
        starts_with(d, "Failed to validate against any schemas allowed by anyOf")) {
      return;
    }

    if (starts_with(d, "Missing required property")) {
      const std::string key = quoted_name(d);
      // Keys only required inside a oneOf branch are alternatives: the oneOf
      // failure itself says which ones (below).
      if (node != nullptr && !is_required(*node, key)) return;
      std::vector<std::string> at = tokens;
      at.push_back(key);
      push(at, "required key '" + key + "' is missing");
      return;
    }

    if (starts_with(d, "Object contains a property that could not be validated")) {
      // valijson names only the first unknown key of an object: report them all.
      const json* value = value_at(tokens);
      const json* props = nullptr;
      if (node != nullptr) {
        if (const auto it = node->find("properties"); it != node->end()) props = &*it;
      }
      if (value == nullptr || !value->is_object() || props == nullptr || !props->is_object()) {
        std::vector<std::string> at = tokens;
        at.push_back(quoted_name(d));
        push(at, "unknown key '" + quoted_name(d) + "'");
        return;
      }
      std::vector<std::string> allowed;
      for (const auto& [k, v] : props->items()) allowed.push_back(k);
      for (const auto& [k, v] : value->items()) {
        if (props->contains(k)) continue;
        std::vector<std::string> at = tokens;
        at.push_back(k);
        push(at, "unknown key '" + k + "' (allowed: " + join(allowed, ", ") + ")");
      }
      return;
    }

    if (starts_with(d, "Failed to validate against any child schemas allowed by oneOf") ||
        starts_with(d, "Failed to validate against exactly one child schema")) {
      const auto keys = node ? key_choice(*node) : std::nullopt;
      if (!keys) {
        if (const auto forms = node ? value_choice(root_, *node) : std::nullopt) {
          push(tokens, "must be " + join_or(*forms) + got(tokens));
        } else {
          push(tokens, "must match exactly one of the allowed forms");
        }
        return;
      }
      std::vector<std::string> found;
      if (const json* value = value_at(tokens); value && value->is_object()) {
        for (const std::string& k : *keys) {
          if (value->contains(k)) found.push_back(k);
        }
      }
      push(tokens, "must have exactly one of " + join(*keys, ", ") + " (found " +
                       (found.empty() ? std::string("none") : join(found, ", ")) + ")");
      return;
    }

    if (node == nullptr) {  // should not happen: keep valijson's own words
      push(tokens, d);
      return;
    }

    if (starts_with(d, "Value type not permitted by 'type' constraint") ||
        starts_with(d, "Failed to match expected value set by 'const'") ||
        starts_with(d, "Failed to match against any enum values")) {
      // A branch of a choice of values: the oneOf failure names every form at once.
      if (value_choice(root_, *node)) return;
      push(tokens, expected(root_, *node) + got(tokens));
      return;
    }

    if (unsigned first = 0, second = 0;
        std::sscanf(d.c_str(), "Elements at indexes #%u and #%u", &first, &second) == 2) {
      // uniqueItems: reported at the later of the two equal items.
      std::vector<std::string> at = tokens;
      at.push_back(std::to_string(second));
      push(at, "repeats item " + std::to_string(first) + got(at) + ": each value may appear once");
      return;
    }

    if (starts_with(d, "Array should contain no")) {
      const json* value = value_at(tokens);
      const std::string has =
          value && value->is_array() ? " (has " + std::to_string(value->size()) + ")" : "";
      push(tokens, expected(root_, *node) + has);
      return;
    }

    // valijson's numbers are printed with std::to_string ("0.000000"): take the
    // bound from the schema instead.
    struct Bound {
      const char* prefix;
      const char* keyword;
      const char* op;
    };
    static const Bound bounds[] = {
        {"Expected number greater than or equal to", "minimum", ">="},
        {"Expected number greater than", "exclusiveMinimum", ">"},
        {"Expected number less than or equal to", "maximum", "<="},
        {"Expected number less than", "exclusiveMaximum", "<"},
    };
    for (const Bound& b : bounds) {
      if (starts_with(d, b.prefix)) {
        if (const auto msg = implausible(*node, b.keyword, value_at(tokens))) {
          // A value on the wrong side of a sign bound is reported by that bound
          // alone ("must be > 0"): it is no unit slip.
          const json* v = value_at(tokens);
          const double x = v->get<double>();
          const auto ex = node->find("exclusiveMinimum");
          const auto mn = node->find("minimum");
          const bool sign = (ex != node->end() && ex->is_number() && x <= ex->get<double>()) ||
                            (mn != node->end() && mn->is_number() && mn->get<double>() == 0 && x < 0);
          if (!sign) push(tokens, *msg);
          return;
        }
        const auto bound = node->find(b.keyword);
        const std::string limit =
            bound != node->end() ? bound->dump() : d.substr(std::string(b.prefix).size() + 1);
        push(tokens, std::string("must be ") + b.op + " " + limit + got(tokens));
        return;
      }
    }

    if (starts_with(d, "Failed to match regex")) {
      push(tokens, "must match the pattern " + node->value("pattern", std::string("?")) +
                       got(tokens));
      return;
    }

    push(tokens, d);
  }

  const json& root_;
  const json& doc_;
  std::vector<SpecIssue> issues_;
  std::set<std::pair<std::string, std::string>> seen_;
};

}  // namespace

std::vector<SpecIssue> validate_against_schema(const std::string& kind, const json& doc) {
  const KindSchema* ks = find_kind_schema(kind);
  if (ks == nullptr) throw std::logic_error("no schema for run kind '" + kind + "'");
  const valijson::Schema& schema = compiled_schema(kind);

  valijson::Validator validator;  // strict types: 1.0 is not an integer, "1" not a number
  valijson::ValidationResults results;
  const valijson::adapters::NlohmannJsonAdapter target(doc);
  if (validator.validate(schema, target, &results)) return {};

  Translator translator(ks->doc, doc);
  valijson::ValidationResults::Error error;
  while (results.popError(error)) translator.add(error.context, error.description);
  return translator.take();
}

}  // namespace tube::spec_detail
