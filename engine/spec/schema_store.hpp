// The run-spec JSON Schemas as the engine uses them (internal to tube_spec).
//
// schemas/*.schema.json are embedded in the binary (schemas/embed.cmake). A kind's
// schema refers to shared definitions in defs.schema.json; here each kind's schema
// is bundled into one self-contained document (the external definitions inlined
// under "definitions", the references rewritten to "#/definitions/..."), which is
// both what valijson validates against and what the server serves, so a client
// never has to resolve a reference to a file it cannot fetch.
//
// The schemas are also the single source of the defaults: apply_defaults() walks
// them. Only `properties` and `items` carry defaults (never oneOf branches, which
// here only say which keys are alternatives).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tube::spec_detail {

// A kind's bundled schema: its text (served as is) and the parsed document.
struct KindSchema {
  std::string text;
  nlohmann::json doc;
};
// nullptr for a kind that is unknown or not available.
const KindSchema* find_kind_schema(const std::string& kind);

// Follows "$ref": "#/..." (local references only: bundled schemas have no other)
// until a node without $ref. Throws std::logic_error on a dangling reference.
const nlohmann::json& resolve_ref(const nlohmann::json& root, const nlohmann::json& node);

// The (resolved) schema node that describes the value at `tokens` (a JSON pointer
// split into unescaped tokens), or nullptr when the schema does not describe it
// (an unknown key). Looks through properties, items and oneOf/anyOf/allOf branches.
const nlohmann::json* schema_node_at(const nlohmann::json& root,
                                     const std::vector<std::string>& tokens);

// Fills every missing key that has a `default` in `node` (resolved against `root`),
// recursively through objects that are present or were just defaulted and through
// array items. Values of the wrong type are left alone (validation reports them).
void apply_defaults(const nlohmann::json& root, const nlohmann::json& node,
                    nlohmann::json& value);

// RFC 6901: tokens joined with '/', each escaped ('~' -> "~0", '/' -> "~1").
std::string json_pointer(const std::vector<std::string>& tokens);

}  // namespace tube::spec_detail
