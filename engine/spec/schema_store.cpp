#include "spec/schema_store.hpp"

#include <map>
#include <set>
#include <stdexcept>

#include "embedded_schemas.hpp"
#include "spec/run_kinds.hpp"

namespace tube::spec_detail {

namespace {

using nlohmann::json;
using nlohmann::ordered_json;

// ordered_json keeps the key order of the source files, so the served schema
// reads like the file a person wrote ("$schema", "title", "description" first).
ordered_json load_embedded(const std::string& file) {
  const auto& files = embedded_schemas();
  const auto it = files.find(file);
  if (it == files.end()) {
    throw std::logic_error("schema file '" + file + "' is not embedded");
  }
  try {
    return ordered_json::parse(it->second);
  } catch (const ordered_json::parse_error& e) {
    throw std::logic_error("embedded schema '" + file + "' is not JSON: " + e.what());
  }
}

// Rewrites every "$ref": "<file>#/definitions/<name>" below `node` to the local
// "#/definitions/<name>" and records <file> in `external`.
void localise_refs(ordered_json& node, std::set<std::string>& external) {
  if (node.is_object()) {
    const auto ref = node.find("$ref");
    if (ref != node.end() && ref->is_string()) {
      const std::string text = ref->get<std::string>();
      const auto hash = text.find('#');
      if (hash != 0) {
        const std::string file = text.substr(0, hash);
        const std::string pointer = hash == std::string::npos ? "" : text.substr(hash + 1);
        if (pointer.rfind("/definitions/", 0) != 0) {
          throw std::logic_error("schema reference '" + text +
                                 "': only <file>#/definitions/<name> can be bundled");
        }
        external.insert(file);
        *ref = "#" + pointer;
      }
    }
    for (auto& [key, child] : node.items()) localise_refs(child, external);
  } else if (node.is_array()) {
    for (auto& child : node) localise_refs(child, external);
  }
}

// The kind's schema with every referenced file's definitions merged into its own
// "definitions" (transitively). A name defined twice differently is a schema bug.
ordered_json bundle(const std::string& file) {
  ordered_json doc = load_embedded(file);
  std::set<std::string> merged{file};
  std::set<std::string> pending;
  localise_refs(doc, pending);
  while (!pending.empty()) {
    const std::string next = *pending.begin();
    pending.erase(pending.begin());
    if (!merged.insert(next).second) continue;
    ordered_json other = load_embedded(next);
    localise_refs(other, pending);
    if (!other.contains("definitions")) continue;
    for (auto& [name, def] : other["definitions"].items()) {
      ordered_json& defs = doc["definitions"];
      if (defs.contains(name) && defs[name] != def) {
        throw std::logic_error("schema definition '" + name + "' of " + next +
                               " clashes with one of " + file);
      }
      defs[name] = def;
    }
  }
  return doc;
}

struct Store {
  std::map<std::string, KindSchema> kinds;
};

const Store& store() {
  // Built once, on first use (thread-safe static initialisation); read-only after.
  static const Store s = [] {
    Store out;
    for (const RunKindInfo& k : run_kind_table()) {
      if (!k.available) continue;
      const ordered_json doc = bundle(k.name + ".schema.json");
      KindSchema ks;
      ks.text = doc.dump(2) + "\n";
      ks.doc = json::parse(ks.text);
      out.kinds.emplace(k.name, std::move(ks));
    }
    return out;
  }();
  return s;
}

const json* default_of(const json& root, const json& node) {
  // A "default" next to a "$ref" (e.g. gravity: vec3 with [0, 0, -9.81]) wins over
  // one inside the referenced definition (e.g. contact's "{}").
  if (const auto it = node.find("default"); it != node.end()) return &*it;
  const json& target = resolve_ref(root, node);
  if (const auto it = target.find("default"); it != target.end()) return &*it;
  return nullptr;
}

}  // namespace

const KindSchema* find_kind_schema(const std::string& kind) {
  const auto& kinds = store().kinds;
  const auto it = kinds.find(kind);
  return it == kinds.end() ? nullptr : &it->second;
}

const json& resolve_ref(const json& root, const json& node) {
  const json* n = &node;
  for (int depth = 0; n->is_object() && n->contains("$ref"); ++depth) {
    const std::string ref = (*n)["$ref"].get<std::string>();
    if (depth > 32 || ref.empty() || ref[0] != '#') {
      throw std::logic_error("schema reference '" + ref + "' cannot be resolved");
    }
    const json::json_pointer ptr(ref.substr(1));
    if (!root.contains(ptr)) {
      throw std::logic_error("schema reference '" + ref + "' is dangling");
    }
    n = &root.at(ptr);
  }
  return *n;
}

const json* schema_node_at(const json& root, const std::vector<std::string>& tokens) {
  const json* node = &resolve_ref(root, root);
  for (const std::string& token : tokens) {
    const json* next = nullptr;
    // The node itself, then its combinator branches (for schemas that put
    // properties inside oneOf alternatives).
    std::vector<const json*> candidates{node};
    for (const char* comb : {"allOf", "anyOf", "oneOf"}) {
      if (const auto it = node->find(comb); it != node->end() && it->is_array()) {
        for (const json& branch : *it) candidates.push_back(&resolve_ref(root, branch));
      }
    }
    for (const json* c : candidates) {
      if (const auto props = c->find("properties"); props != c->end()) {
        if (const auto p = props->find(token); p != props->end()) {
          next = &*p;
          break;
        }
      }
      if (const auto items = c->find("items"); items != c->end() && items->is_object() &&
          !token.empty() && token.find_first_not_of("0123456789") == std::string::npos) {
        next = &*items;
        break;
      }
    }
    if (next == nullptr) return nullptr;
    node = &resolve_ref(root, *next);
  }
  return node;
}

void apply_defaults(const json& root, const json& node, json& value) {
  const json& schema = resolve_ref(root, node);
  if (value.is_object()) {
    const auto props = schema.find("properties");
    if (props == schema.end()) return;
    for (const auto& [key, sub] : props->items()) {
      if (!value.contains(key)) {
        // "default": null next to a $ref: no default here, even if the
        // referenced definition has one (oedometer.sample.deposition).
        const json* def = default_of(root, sub);
        if (def == nullptr || def->is_null()) continue;
        value[key] = *def;
      }
      apply_defaults(root, sub, value[key]);
    }
  } else if (value.is_array()) {
    const auto items = schema.find("items");
    if (items == schema.end() || !items->is_object()) return;
    for (json& element : value) apply_defaults(root, *items, element);
  }
}

std::string json_pointer(const std::vector<std::string>& tokens) {
  std::string out;
  for (const std::string& token : tokens) {
    out += '/';
    for (const char c : token) {
      if (c == '~') {
        out += "~0";
      } else if (c == '/') {
        out += "~1";
      } else {
        out += c;
      }
    }
  }
  return out;
}

}  // namespace tube::spec_detail
