#include "spec/parse.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include "spec/schema_store.hpp"
#include "spec/schema_validate.hpp"

namespace tube {

namespace {

using nlohmann::json;
using spec_detail::json_pointer;

// |q| and |n| may differ from 1 by this much (rounding of hand-written values such
// as 0.7071068); the parsed vector is normalised exactly. (Messages say "1e-6".)
constexpr double kUnitTolerance = 1e-6;

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string join_kinds(bool available_only) {
  std::string out;
  for (const auto& k : spec_detail::known_kinds()) {
    if (available_only && !k.available) continue;
    if (!out.empty()) out += ", ";
    out += k.name;
  }
  return out;
}

[[noreturn]] void fail(std::string pointer, std::string message, bool syntax = false) {
  throw SpecError(std::vector<SpecIssue>{{std::move(pointer), std::move(message)}}, syntax);
}

// ---------------------------------------------------------------------------
// Step 1: JSON text. nlohmann refuses a number that overflows a double ("1e999":
// out_of_range 406) and stops there. Such a document is JSON all the same (RFC
// 8259 leaves the range of numbers to the reader), so it deserves issues at the
// pointers of the values (HTTP 422) with everything else reported too, not one
// "bad JSON" (400). So each overflowing literal is swapped for a marker string,
// the text parsed again, and the markers turned into +-inf, which step 4a reports.
// (A syntax error later on the same line then reports a column shifted by the
// marker's length; lines are unaffected.)

constexpr const char* kOverflowMark = "\x01tube-overflow:";

// nlohmann's own DOM builder, except that it remembers where a number overflowed
// instead of throwing (the parser calls parse_error() of the handler type it is
// given, so this hides the base's).
class OverflowAwareDom : public nlohmann::detail::json_sax_dom_parser<json> {
 public:
  using Base = nlohmann::detail::json_sax_dom_parser<json>;
  explicit OverflowAwareDom(json& root) : Base(root, /*allow_exceptions=*/true) {}

  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    if (ex.id == 406) {
      overflow_end = position;  // bytes read: the end of the number's token
      overflow_token = token;
      return false;
    }
    return Base::parse_error(position, token, ex);  // throws json::parse_error
  }

  std::optional<std::size_t> overflow_end;
  std::string overflow_token;
};

void restore_overflows(json& value) {
  if (value.is_string()) {
    const std::string& s = value.get_ref<const std::string&>();
    if (s.rfind(kOverflowMark, 0) == 0) {
      const std::size_t n = std::strlen(kOverflowMark);
      const double inf = std::numeric_limits<double>::infinity();
      value = s.size() > n && s[n] == '-' ? -inf : inf;
    }
  } else if (value.is_structured()) {
    for (json& child : value) restore_overflows(child);
  }
}

json parse_json_text(std::string text) {
  try {
    for (;;) {
      json doc;
      OverflowAwareDom sax(doc);
      if (json::sax_parse(text, &sax)) {
        restore_overflows(doc);
        return doc;
      }
      const std::string token = sax.overflow_token;
      const std::size_t end = sax.overflow_end.value_or(0);
      if (token.empty() || end < token.size() ||
          text.compare(end - token.size(), token.size(), token) != 0) {
        fail("", "invalid JSON: number overflow parsing '" + token + "'", true);
      }
      text.replace(end - token.size(), token.size(),
                   "\"\\u0001tube-overflow:" + token + "\"");
    }
  } catch (const json::exception& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line 3, column 5:
    // ..."; the bracketed id means nothing to a user.
    std::string what = e.what();
    if (const auto close = what.find("] "); what.rfind("[json.exception", 0) == 0 &&
                                            close != std::string::npos) {
      what = what.substr(close + 2);
    }
    fail("", "invalid JSON: " + what, true);
  }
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
  for (const auto& k : spec_detail::known_kinds()) {
    if (kind != k.name) continue;
    if (!k.available) {
      fail("/kind", "kind '" + kind + "' is not available yet in this engine version (available: " +
                        join_kinds(true) + ")");
    }
    return kind;
  }
  fail("/kind", "unknown kind '" + kind + "' (known kinds: " + join_kinds(false) + ")");
}

// ---------------------------------------------------------------------------
// Step 4a: numbers no double or int64 can hold. JSON has no NaN or infinity, but
// an overflowing literal (1e999) arrives here as inf (see step 1), and a document
// built in C++ can hold anything. nlohmann keeps integers above 2^63 - 1 as
// unsigned, which valijson reads back as negative int64: catch them first too.

void find_unrepresentable(const json& value, std::vector<std::string>& tokens,
                          std::vector<SpecIssue>& issues) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) {
    issues.push_back({json_pointer(tokens), std::isnan(value.get<double>())
                                                ? "must be a finite number (got NaN)"
                                                : "must be a finite number (the value overflows a double)"});
  } else if (value.is_number_unsigned() &&
             value.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) {
    issues.push_back({json_pointer(tokens), "is too large (integers are at most 2^63 - 1)"});
  } else if (value.is_object()) {
    for (const auto& [key, child] : value.items()) {
      tokens.push_back(key);
      find_unrepresentable(child, tokens, issues);
      tokens.pop_back();
    }
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      tokens.push_back(std::to_string(i));
      find_unrepresentable(value[i], tokens, issues);
      tokens.pop_back();
    }
  }
}

// ---------------------------------------------------------------------------
// Step 4b: checks a schema cannot express. They run on the defaulted document
// even when the schema found problems (so that one round trip reports
// everything), hence every accessor is defensive and a check is skipped when a
// value it needs already has an issue.

class SemanticChecks {
 public:
  SemanticChecks(const json& doc, std::vector<SpecIssue>& issues) : doc_(doc), issues_(issues) {}

  void run() {
    if (const json* bodies = child(doc_, "bodies"); bodies && bodies->is_array()) {
      for (std::size_t i = 0; i < bodies->size(); ++i) {
        check_body((*bodies)[i], "/bodies/" + std::to_string(i));
      }
    }
    check_walls();
    check_shell();
  }

 private:
  static const json* child(const json& obj, const char* key) {
    if (!obj.is_object()) return nullptr;
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  // The numbers of an array of exactly n finite numbers.
  static std::optional<std::vector<double>> numbers(const json* v, std::size_t n) {
    if (v == nullptr || !v->is_array() || v->size() != n) return std::nullopt;
    std::vector<double> out;
    for (const json& x : *v) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) return std::nullopt;
      out.push_back(x.get<double>());
    }
    return out;
  }

  static std::optional<double> number(const json* v) {
    if (v == nullptr || !v->is_number() || !std::isfinite(v->get<double>())) return std::nullopt;
    return v->get<double>();
  }

  // True when no issue was reported at `pointer` or below it.
  bool clean(const std::string& pointer) const {
    for (const SpecIssue& issue : issues_) {
      if (issue.pointer == pointer || issue.pointer.rfind(pointer + "/", 0) == 0) return false;
    }
    return true;
  }

  void add(std::string pointer, std::string message) {
    issues_.push_back({std::move(pointer), std::move(message)});
  }

  void check_unit(const json* v, std::size_t n, const std::string& pointer, const char* what) {
    const auto x = numbers(v, n);
    if (!x || !clean(pointer)) return;
    double sq = 0;
    for (double c : *x) sq += c * c;
    const double norm = std::sqrt(sq);
    if (norm == 0) {
      add(pointer, std::string("must be ") + what + ", not zero-length");
    } else if (std::abs(norm - 1) > kUnitTolerance) {
      add(pointer, std::string("must be ") + what + ": its length is " + fmt(norm) +
                       " (tolerance 1e-6)");
    }
  }

  void check_body(const json& body, const std::string& at) {
    check_unit(child(body, "orientation"), 4, at + "/orientation", "a unit quaternion [w, x, y, z]");
    const json* shape = child(body, "shape");
    if (const json* box = shape ? child(*shape, "box") : nullptr) {
      check_box(*box, at + "/shape/box");
    }
    if (const json* poly = shape ? child(*shape, "polyhedron") : nullptr) {
      check_polyhedron(*poly, at + "/shape/polyhedron");
    }
  }

  void check_box(const json& box, const std::string& at) {
    const auto size = numbers(child(box, "size"), 3);
    const auto r = number(child(box, "rounding_radius"));
    if (!size || !r || !clean(at + "/size") || !clean(at + "/rounding_radius")) return;
    const double smallest = *std::min_element(size->begin(), size->end());
    if (2 * *r >= smallest) {
      add(at + "/rounding_radius", "must be less than half the smallest size, " +
                                       fmt(smallest / 2) + " m (size is the outer extent, "
                                       "rounding included)");
    }
  }

  void check_polyhedron(const json& poly, const std::string& at) {
    const json* vertices = child(poly, "vertices");
    const json* faces = child(poly, "faces");
    if (!vertices || !vertices->is_array() || !faces || !faces->is_array()) return;
    const std::size_t n = vertices->size();
    for (std::size_t f = 0; f < faces->size(); ++f) {
      const json& face = (*faces)[f];
      if (!face.is_array()) continue;
      for (std::size_t k = 0; k < face.size(); ++k) {
        const json& index = face[k];
        if (!index.is_number_integer()) continue;
        if (index.get<std::int64_t>() >= static_cast<std::int64_t>(n)) {
          add(at + "/faces/" + std::to_string(f) + "/" + std::to_string(k),
              "vertex index " + index.dump() + " is out of range: the polyhedron has " +
                  std::to_string(n) + " vertices (0.." + std::to_string(n - 1) + ")");
        }
      }
    }
  }

  void check_walls() {
    const json* walls = child(doc_, "walls");
    if (!walls || !walls->is_array()) return;
    std::map<std::string, std::size_t> first_use;
    for (std::size_t i = 0; i < walls->size(); ++i) {
      const json& wall = (*walls)[i];
      const std::string at = "/walls/" + std::to_string(i);
      if (const json* name = child(wall, "name"); name && name->is_string()) {
        const auto [it, fresh] = first_use.emplace(name->get<std::string>(), i);
        if (!fresh) {
          add(at + "/name", "duplicate wall name '" + it->first + "' (first used by /walls/" +
                                std::to_string(it->second) + ")");
        }
      }
      if (const json* plane = child(wall, "plane")) {
        check_unit(child(*plane, "normal"), 3, at + "/plane/normal", "a unit vector");
      }
      if (const json* cylinder = child(wall, "cylinder")) {
        check_unit(child(*cylinder, "axis"), 3, at + "/cylinder/axis", "a unit vector");
      }
    }
  }

  void check_shell() {
    const json* shell = child(doc_, "shell");
    if (!shell) return;
    const auto outer = number(child(*shell, "outer_radius"));
    const auto inner = number(child(*shell, "inner_radius"));
    const auto length = number(child(*shell, "length"));
    const auto r = number(child(*shell, "rounding_radius"));
    if (!outer || !inner || !length || !r) return;
    for (const char* key : {"outer_radius", "inner_radius", "length", "rounding_radius"}) {
      if (!clean(std::string("/shell/") + key)) return;
    }
    if (*inner >= *outer) {
      add("/shell/inner_radius", "must be less than outer_radius (" + fmt(*outer) + " m)");
    } else if (*outer - *inner <= 2 * *r) {
      add("/shell/rounding_radius",
          "must be less than half the wall thickness (outer_radius - inner_radius) / 2 = " +
              fmt((*outer - *inner) / 2) + " m");
    }
    if (*length <= 2 * *r) {
      add("/shell/length", "must be greater than 2 * rounding_radius = " + fmt(2 * *r) + " m");
    }
  }

  const json& doc_;
  std::vector<SpecIssue>& issues_;
};

// ---------------------------------------------------------------------------
// Step 5: the document is valid and complete; fill the structs. Every key read
// here is present (required, or defaulted by the schema), except the optional
// ones handled explicitly.

Vec3 vec3(const json& v) { return Vec3(v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()); }

ShapeSpec to_shape(const json& shape) {
  ShapeSpec s;
  if (const auto it = shape.find("sphere"); it != shape.end()) {
    s.kind = ShapeSpec::Kind::sphere;
    s.radius = it->at("radius").get<double>();
  } else if (const auto it = shape.find("box"); it != shape.end()) {
    s.kind = ShapeSpec::Kind::box;
    s.size = vec3(it->at("size"));
    s.rounding_radius = it->at("rounding_radius").get<double>();
  } else if (shape.contains("shell_sector")) {
    s.kind = ShapeSpec::Kind::shell_sector;
  } else {
    const json& p = shape.at("polyhedron");
    s.kind = ShapeSpec::Kind::polyhedron;
    for (const json& v : p.at("vertices")) s.vertices.push_back(vec3(v));
    s.faces = p.at("faces").get<std::vector<std::vector<int>>>();
    s.rounding_radius = p.at("rounding_radius").get<double>();
  }
  return s;
}

BodySpec to_body(const json& b) {
  BodySpec body;
  body.shape = to_shape(b.at("shape"));
  body.density = b.at("density").get<double>();
  body.position = vec3(b.at("position"));
  const json& q = b.at("orientation");
  body.orientation = Quat(q.at(0).get<double>(), q.at(1).get<double>(), q.at(2).get<double>(),
                          q.at(3).get<double>())
                         .normalized();
  body.velocity = vec3(b.at("velocity"));
  body.angular_velocity = vec3(b.at("angular_velocity"));
  body.driven = b.at("driven").get<bool>();
  return body;
}

WallSpec to_wall(const json& w) {
  WallSpec wall;
  wall.name = w.at("name").get<std::string>();
  wall.velocity = vec3(w.at("velocity"));
  if (const auto it = w.find("plane"); it != w.end()) {
    wall.kind = WallSpec::Kind::plane;
    wall.point = vec3(it->at("point"));
    wall.normal = vec3(it->at("normal")).normalized();
  } else {
    const json& c = w.at("cylinder");
    wall.kind = WallSpec::Kind::cylinder;
    wall.point = vec3(c.at("axis_point"));
    wall.axis = vec3(c.at("axis")).normalized();
    wall.radius = c.at("radius").get<double>();
  }
  return wall;
}

// Keys shared by every kind: run identity and the physics settings.
void fill_common(const json& r, RunSpec& spec) {
  spec.kind = r.at("kind").get<std::string>();
  spec.name = r.at("name").get<std::string>();
  spec.seed = r.at("seed").get<std::uint64_t>();
  if (const auto it = r.find("threads"); it != r.end()) spec.threads = it->get<int>();

  const json& c = r.at("contact");
  spec.contact.kn = c.at("kn").get<double>();
  spec.contact.kt = c.at("kt").get<double>();
  spec.contact.friction = c.at("friction").get<double>();
  spec.contact.wall_friction = c.at("wall_friction").get<double>();
  spec.contact.normal_damping = c.at("normal_damping").get<double>();

  const json& b = r.at("bond");
  spec.bond.kI = b.at("kI").get<double>();
  spec.bond.kII = b.at("kII").get<double>();
  spec.bond.fI = b.at("fI").get<double>();
  spec.bond.fII = b.at("fII").get<double>();
  spec.bond.q = b.at("q").get<double>();
  spec.bond.weibull_modulus = b.at("weibull_modulus").get<double>();

  const json& t = r.at("time");
  if (const auto it = t.find("dt"); it != t.end()) spec.time.dt = it->get<double>();
  spec.time.numerical_damping = t.at("numerical_damping").get<double>();

  const json& o = r.at("output");
  spec.output.history_every = o.at("history_every").get<double>();
  spec.output.snapshot_every = o.at("snapshot_every").get<double>();

  const json& s = r.at("shell");
  spec.shell.outer_radius = s.at("outer_radius").get<double>();
  spec.shell.inner_radius = s.at("inner_radius").get<double>();
  spec.shell.length = s.at("length").get<double>();
  spec.shell.sectors = s.at("sectors").get<int>();
  spec.shell.rounding_radius = s.at("rounding_radius").get<double>();
  spec.shell_density = s.at("density").get<double>();
}

void fill_scene(const json& r, RunSpec& spec) {
  spec.scene.duration = r.at("duration").get<double>();
  spec.scene.gravity = vec3(r.at("gravity"));
  for (const json& b : r.at("bodies")) spec.scene.bodies.push_back(to_body(b));
  for (const json& w : r.at("walls")) spec.scene.walls.push_back(to_wall(w));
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

RunSpec parse_spec(const std::string& json_text) { return parse_spec(parse_json_text(json_text)); }

RunSpec parse_spec(const char* json_text) { return parse_spec(std::string(json_text)); }

RunSpec parse_spec(const json& doc) {
  const std::string kind = checked_kind(doc);
  const spec_detail::KindSchema& schema = *spec_detail::find_kind_schema(kind);

  // Defaults first, then validation of the completed document: what is validated
  // is exactly what runs, defaults included.
  json resolved = doc;
  spec_detail::apply_defaults(schema.doc, schema.doc, resolved);

  std::vector<SpecIssue> issues;
  std::vector<std::string> tokens;
  find_unrepresentable(doc, tokens, issues);
  std::set<std::string> unrepresentable;
  for (const SpecIssue& issue : issues) unrepresentable.insert(issue.pointer);
  for (SpecIssue& issue : spec_detail::validate_against_schema(kind, resolved)) {
    // "-inf must be > 0" adds nothing to "must be a finite number".
    if (!unrepresentable.count(issue.pointer)) issues.push_back(std::move(issue));
  }
  SemanticChecks(resolved, issues).run();

  if (!issues.empty()) {
    std::stable_sort(issues.begin(), issues.end(), [](const SpecIssue& a, const SpecIssue& b) {
      return pointer_less(a.pointer, b.pointer);
    });
    throw SpecError(std::move(issues));
  }

  // The one default that depends on another value, so the schema can only
  // describe it: a thousand history rows over the run.
  json& output = resolved["output"];
  if (!output.contains("history_every")) {
    output["history_every"] = resolved.at("duration").get<double>() / 1000;
  }

  RunSpec spec;
  fill_common(resolved, spec);
  if (kind == "scene") fill_scene(resolved, spec);
  spec.resolved = std::move(resolved);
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
  for (const auto& k : spec_detail::known_kinds()) {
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
