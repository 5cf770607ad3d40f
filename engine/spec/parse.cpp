#include "spec/parse.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <numbers>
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

// Each dimension of a shell sector's core (its inner face's width, its radial depth,
// its length) must exceed this fraction of the shell's size, max(R_ext, L / 2):
// a core thinner than that is a degenerate polyhedron that make_shell_sector (or
// its planarity and convexity checks, tolerance 1e-9 x size) refuses, and it would
// be no physical shell anyway.
constexpr double kShellMargin = 1e-6;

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

// Deepest nesting of objects and arrays a spec may have (a run spec needs 6:
// /bodies/0/shape/polyhedron/faces/0). The checks below walk the document
// recursively; without a bound, a body of a million '[' (1 MB, under the server's
// --max-body) overflowed the stack and killed the process (found while writing
// the fuzz harness of issue 17).
constexpr int kMaxDepth = 64;
const std::string kTooDeep = "the document nests objects and arrays deeper than " + std::to_string(kMaxDepth) +
                             " levels (a run spec needs at most 6)";

// nlohmann's own DOM builder, except that it remembers where a number overflowed
// instead of throwing (the parser calls parse_error() of the handler type it is
// given, so this hides the base's).
class OverflowAwareDom : public nlohmann::detail::json_sax_dom_parser<json> {
 public:
  using Base = nlohmann::detail::json_sax_dom_parser<json>;
  explicit OverflowAwareDom(json& root) : Base(root, /*allow_exceptions=*/true) {}

  // Nesting is bounded (kMaxDepth): what follows walks the document recursively.
  bool start_object(std::size_t n) { return ++depth_ <= kMaxDepth ? Base::start_object(n) : too_deep(); }
  bool start_array(std::size_t n) { return ++depth_ <= kMaxDepth ? Base::start_array(n) : too_deep(); }
  bool end_object() {
    --depth_;
    return Base::end_object();
  }
  bool end_array() {
    --depth_;
    return Base::end_array();
  }
  bool too_deep() {
    nested_too_deep = true;
    return false;
  }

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
  bool nested_too_deep = false;

 private:
  int depth_ = 0;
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
      if (sax.nested_too_deep) fail("", kTooDeep);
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

// Table 1 of the paper: mould diameter (m) and number of shells of samples 1..6.
constexpr std::array<std::pair<double, int>, 6> kPresets{{
    {0.35, 1926}, {0.35, 1579}, {0.35, 1105}, {0.35, 790}, {0.25, 1047}, {0.11, 203}}};

class SemanticChecks {
 public:
  // given: the document as the user wrote it (before defaults), for checks on
  // what was given explicitly.
  SemanticChecks(const json& doc, std::vector<SpecIssue>& issues, const json* given = nullptr)
      : doc_(doc), issues_(issues), given_(given) {}

  void run() {
    if (const json* bodies = child(doc_, "bodies"); bodies && bodies->is_array()) {
      for (std::size_t i = 0; i < bodies->size(); ++i) {
        check_body((*bodies)[i], "/bodies/" + std::to_string(i));
      }
    }
    check_walls();
    check_clusters();
    if (const json* shells = child(doc_, "shells"); shells && shells->is_array()) {
      for (std::size_t i = 0; i < shells->size(); ++i) {
        const std::string at = "/shells/" + std::to_string(i) + "/orientation";
        check_unit(child((*shells)[i], "orientation"), 4, at, "a unit quaternion [w, x, y, z]");
      }
    }
    check_shell();
    check_radial();
    check_deposition();
    check_time();
  }

 private:
  void check_time() {
    if (!given_) return;
    const json* t = child(*given_, "time");
    if (!t) return;
    const json* a = child(*t, "adaptive");
    if (child(*t, "dt") && a && a->is_boolean() && a->get<bool>()) {
      issues_.push_back({"/time/adaptive",
                         "must not be true when time.dt is given (a given dt is a fixed step; "
                         "leave dt out for the adaptive step)"});
    }
  }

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

  // Each listed body exists in /bodies and is in no other cluster (a driven body
  // may be bonded: its bonds carry force like any other, recorded as its reaction)
  // (a body listed twice in one cluster is the schema's uniqueItems).
  void check_clusters() {
    const json* clusters = child(doc_, "clusters");
    if (!clusters || !clusters->is_array()) return;
    const json* bodies = child(doc_, "bodies");
    const std::size_t n = bodies && bodies->is_array() ? bodies->size() : 0;
    std::map<std::int64_t, std::string> first_listing;  // body -> pointer
    for (std::size_t i = 0; i < clusters->size(); ++i) {
      const json* list = child((*clusters)[i], "bodies");
      if (!list || !list->is_array()) continue;
      std::set<std::int64_t> here;
      for (std::size_t k = 0; k < list->size(); ++k) {
        const json& index = (*list)[k];
        if (!index.is_number_integer() || index.get<std::int64_t>() < 0) continue;  // schema
        const std::int64_t b = index.get<std::int64_t>();
        const std::string at = "/clusters/" + std::to_string(i) + "/bodies/" + std::to_string(k);
        if (b >= static_cast<std::int64_t>(n)) {
          add(at, "body index " + std::to_string(b) + " is out of range: /bodies has " +
                      std::to_string(n) + " bodies" +
                      (n > 0 ? " (0.." + std::to_string(n - 1) + ")" : std::string()) +
                      " (the sectors of /shells are bonded already and cannot be listed)");
          continue;
        }
        if (!here.insert(b).second) continue;
        if (const auto [it, fresh] = first_listing.emplace(b, at); !fresh) {
          add(at, "body " + std::to_string(b) + " is already in a cluster (" + it->second +
                      "): a body belongs to at most one cluster");
        }
      }
    }
  }

  // Everything make_shell_sector (engine/geometry/shape.cpp) requires, each at the
  // pointer of the parameter to change, so that a user never meets a geometry
  // exception for shell parameters.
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
    const double margin = kShellMargin * std::max(*outer, *length / 2);
    bool valid = true;
    if (*inner >= *outer) {
      add("/shell/inner_radius", "must be less than outer_radius (" + fmt(*outer) + " m)");
      valid = false;
    } else if (*outer - *inner - 2 * *r <= margin) {
      add("/shell/rounding_radius",
          "must be less than half the wall thickness (outer_radius - inner_radius) / 2 = " +
              fmt((*outer - *inner) / 2) + " m (got " + fmt(*r) +
              " m): the sector's core needs a radial depth");
      valid = false;
    }
    if (*length - 2 * *r <= margin) {
      add("/shell/length", "must be greater than 2 * rounding_radius = " + fmt(2 * *r) +
                               " m (got " + fmt(*length) + " m): the sector's core needs a length");
      valid = false;
    }
    const json* sectors = child(*shell, "sectors");
    if (!valid || !sectors || !sectors->is_number_integer() || !clean("/shell/sectors")) return;
    const int n = sectors->get<int>();  // 3..360 (schema)
    if (inner_face_width(*inner, *r, n) <= margin) {
      // The largest count that fits (the width falls as n grows): below n, and near
      // pi / asin(r / (inner_radius + r)), where the width is zero.
      const double zero_at = std::numbers::pi / std::asin(*r / (*inner + *r));
      int n_max = static_cast<int>(std::min<double>(zero_at + 1, n - 1));
      while (n_max >= 3 && inner_face_width(*inner, *r, n_max) <= margin) --n_max;
      const double s = std::sin(std::numbers::pi / n);
      const bool within_margin = (*inner + *r) * s > *r;
      add("/shell/sectors",
          "too many sectors for these radii: the inner core vertices of a sector, offset by "
          "rounding_radius from each cut plane, meet or cross unless (inner_radius + "
          "rounding_radius) * sin(pi / sectors) > rounding_radius, and here it is " +
              fmt((*inner + *r) * s) + (within_margin ? " m, less than 1e-6 x the shell's size above "
                                                       : " m <= ") +
              fmt(*r) + " m; " +
              (n_max >= 3 ? "at most " + std::to_string(n_max) + " sectors fit these radii"
                          : std::string("no number of sectors (>= 3) fits these radii")) +
              ", or rounding_radius must be below inner_radius * sin(pi / sectors) / (1 - "
              "sin(pi / sectors)) = " +
              fmt(*inner * s / (1 - s)) + " m");
      return;
    }
    // Backstop: the conditions above are make_shell_sector's own; should it still
    // refuse (a core within rounding of its tolerances), say so at /shell.
    ShellGeometry g;
    g.outer_radius = *outer;
    g.inner_radius = *inner;
    g.length = *length;
    g.sectors = n;
    g.rounding_radius = *r;
    try {
      (void)make_shell_sector(g);
    } catch (const std::exception& e) {
      add("/shell", std::string("these parameters do not give a valid shell sector: ") + e.what());
    }
  }

  // Width of the inner face of a sector's core (m): its two inner vertices sit on the
  // circle inner_radius + r at the polar angles +-(pi / n - asin(r / (inner_radius + r))),
  // offset by r from the cut planes; negative when they have crossed.
  static double inner_face_width(double inner, double r, int n) {
    const double rho = inner + r;
    return 2 * rho * std::sin(std::numbers::pi / n - std::asin(r / rho));
  }

  // The radial run: a named orientation puts the same feature (a cut plane, or a
  // sector's middle) under both plates, which needs an even number of sectors; and
  // max_displacement cannot exceed the safety limit that stops every run.
  // A preset sets mould_diameter and clusters: giving them too is ambiguous
  // (looked up in the document as given: the defaults fill both keys).
  void check_deposition() {
    const json* kind = child(doc_, "kind");
    if (!kind || !kind->is_string()) return;
    const json* group = nullptr;
    std::string at;
    if (*kind == "deposition") {
      group = child(doc_, "deposition");
      at = "/deposition";
    } else if (*kind == "oedometer") {
      const json* o = child(doc_, "oedometer");
      const json* sample = o ? child(*o, "sample") : nullptr;
      group = sample ? child(*sample, "deposition") : nullptr;
      at = "/oedometer/sample/deposition";
    }
    const json* preset = group ? child(*group, "preset") : nullptr;
    if (!preset || !preset->is_number_integer()) return;
    const int p = preset->get<int>();
    if (p < 1 || p > 6) return;  // the schema reports it
    const json preset_values = {{"mould_diameter", kPresets[p - 1].first},
                                {"clusters", kPresets[p - 1].second}};
    for (const char* key : {"clusters", "mould_diameter"}) {
      const json::json_pointer ptr(at + "/" + key);
      // A stored resolved spec repeats the preset's own values: those are fine.
      if (given_ && given_->contains(ptr) && given_->at(ptr) != preset_values.at(key)) {
        add(at + "/" + key, std::string("cannot be given with a preset, which sets it to ") +
                                preset_values.at(key).dump() + " (remove " + key + " or preset)");
      }
    }
  }

  void check_radial() {
    const json* kind = child(doc_, "kind");
    const json* radial = child(doc_, "radial");
    if (!kind || *kind != "radial" || !radial) return;
    const json* shell = child(doc_, "shell");
    const json* sectors = shell ? child(*shell, "sectors") : nullptr;
    const json* orientation = child(*radial, "orientation");
    if (orientation && orientation->is_string() && clean("/radial/orientation") && sectors &&
        sectors->is_number_integer() && clean("/shell/sectors") &&
        sectors->get<std::int64_t>() % 2 != 0) {
      const std::string name = orientation->get<std::string>();
      add("/radial/orientation",
          "\"" + name + "\"" + (name == "cut_under_plates" ? " (the default orientation)" : "") +
              " needs an even number of sectors, to put the same feature under both plates, "
              "but /shell/sectors is " + std::to_string(sectors->get<std::int64_t>()) +
              ": give the rotation in degrees instead");
    }
    const auto max_disp = number(child(*radial, "max_displacement"));
    const auto inner = shell ? number(child(*shell, "inner_radius")) : std::nullopt;
    if (max_disp && inner && clean("/radial/max_displacement") && clean("/shell/inner_radius") &&
        *max_disp > 2 * *inner) {
      add("/radial/max_displacement",
          "must be at most the shell's inner diameter 2 * inner_radius = " + fmt(2 * *inner) +
              " m (got " + fmt(*max_disp) + " m): the run's safety limit");
    }
  }

  const json& doc_;
  std::vector<SpecIssue>& issues_;
  const json* given_;
};

// ---------------------------------------------------------------------------
// Step 5: the document is valid and complete; fill the structs. Every key read
// here is present (required, or defaulted by the schema), except the optional
// ones handled explicitly.

Vec3 vec3(const json& v) { return Vec3(v.at(0).get<double>(), v.at(1).get<double>(), v.at(2).get<double>()); }

Quat unit_quat(const json& q) {
  return Quat(q.at(0).get<double>(), q.at(1).get<double>(), q.at(2).get<double>(),
              q.at(3).get<double>())
      .normalized();
}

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
  body.orientation = unit_quat(b.at("orientation"));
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
  spec.contact.max_overlap = c.at("max_overlap").get<double>();
  if (const auto it = c.find("neighbor_skin"); it != c.end()) spec.contact.neighbor_skin = it->get<double>();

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
  spec.time.dt_fraction = t.at("dt_fraction").get<double>();
  // A given dt is a fixed step: the adaptive default (true for the experiment
  // kinds) does not apply; an explicit "adaptive": true with it is an error
  // (SemanticChecks).
  spec.time.adaptive = !spec.time.dt && t.at("adaptive").get<bool>();

  const json& o = r.at("output");
  spec.output.history_every = o.at("history_every").get<double>();
  spec.output.snapshot_every = o.at("snapshot_every").get<double>();
  spec.output.mesh = o.at("mesh").get<bool>();

  const json& s = r.at("shell");
  spec.shell.outer_radius = s.at("outer_radius").get<double>();
  spec.shell.inner_radius = s.at("inner_radius").get<double>();
  spec.shell.length = s.at("length").get<double>();
  spec.shell.sectors = s.at("sectors").get<int>();
  spec.shell.rounding_radius = s.at("rounding_radius").get<double>();
  spec.shell_density = s.at("density").get<double>();
}

ShellSpec to_shell(const json& s) {
  ShellSpec shell;
  shell.position = vec3(s.at("position"));
  shell.orientation = unit_quat(s.at("orientation"));
  shell.velocity = vec3(s.at("velocity"));
  shell.angular_velocity = vec3(s.at("angular_velocity"));
  return shell;
}

void fill_scene(const json& r, RunSpec& spec) {
  spec.scene.duration = r.at("duration").get<double>();
  spec.scene.gravity = vec3(r.at("gravity"));
  for (const json& b : r.at("bodies")) spec.scene.bodies.push_back(to_body(b));
  for (const json& w : r.at("walls")) spec.scene.walls.push_back(to_wall(w));
  for (const json& c : r.at("clusters")) {
    spec.scene.clusters.push_back({c.at("bodies").get<std::vector<int>>()});
  }
  for (const json& s : r.at("shells")) spec.scene.shells.push_back(to_shell(s));
}

// After fill_common (the named orientations depend on shell.sectors).
void fill_radial(const json& r, RunSpec& spec) {
  spec.radial.gravity = vec3(r.at("gravity"));
  const json& p = r.at("radial");
  spec.radial.plate_velocity = p.at("plate_velocity").get<double>();
  if (const auto it = p.find("max_displacement"); it != p.end()) {
    spec.radial.max_displacement = it->get<double>();
  }
  const json& o = p.at("orientation");
  if (o.is_string()) {
    spec.radial.orientation = o.get<std::string>();
    const bool sector = spec.radial.orientation == "sector_under_plates";
    spec.radial.orientation_angle = sector ? std::numbers::pi / spec.shell.sectors : 0;
  } else {
    const double degrees = o.get<double>();
    spec.radial.orientation = fmt(degrees) + " deg";
    spec.radial.orientation_angle = degrees * std::numbers::pi / 180;
  }
}

DepositionSpec to_deposition(const json& d, const Vec3& gravity) {
  DepositionSpec out;
  if (const auto it = d.find("preset"); it != d.end()) {
    out.preset = it->get<int>();
    out.mould_diameter = kPresets[*out.preset - 1].first;
    out.clusters = kPresets[*out.preset - 1].second;
  } else {
    out.mould_diameter = d.at("mould_diameter").get<double>();
    out.clusters = d.at("clusters").get<int>();
  }
  out.friction = d.at("friction").get<double>();
  out.wall_friction = d.at("wall_friction").get<double>();
  out.initial_speed = d.at("initial_speed").get<double>();
  out.rest_kinetic_energy = d.at("rest_kinetic_energy").get<double>();
  out.rest_time = d.at("rest_time").get<double>();
  out.max_time = d.at("max_time").get<double>();
  out.grid_gap = d.at("grid_gap").get<double>();
  out.seating_stress = d.at("seating_stress").get<double>();
  out.seating_velocity = d.at("seating_velocity").get<double>();
  out.rigid_shells = d.at("rigid_shells").get<bool>();
  out.horizontal = d.at("orientations").get<std::string>() == "horizontal";
  out.gravity = gravity;
  return out;
}

void fill_deposition(const json& r, RunSpec& spec) {
  spec.deposition = to_deposition(r.at("deposition"), vec3(r.at("gravity")));
}

void fill_oedometer(const json& r, RunSpec& spec) {
  const json& o = r.at("oedometer");
  OedometerSpec& out = spec.oedometer;
  const json& sample = o.at("sample");
  if (sample.contains("file")) {
    out.source = OedometerSpec::Source::file;
    out.sample_file = sample.at("file").get<std::string>();
  } else if (sample.contains("run")) {
    out.source = OedometerSpec::Source::run;
    out.sample_run = sample.at("run").get<std::string>();
  } else {
    out.source = OedometerSpec::Source::deposition;
    out.deposition = to_deposition(sample.at("deposition"), vec3(r.at("gravity")));
  }
  out.accept_unsettled = sample.value("accept_unsettled", false);
  out.plate_velocity = o.at("plate_velocity").get<double>();
  out.max_strain = o.at("max_strain").get<double>();
  out.friction = o.at("friction").get<double>();
  out.gravity = vec3(r.at("gravity"));
}

// output.history_every when absent: the defaults that depend on other values, so
// the schema can only describe them (defs.schema.json). A scene: a thousand rows
// over its duration. A radial run has no duration: rows at a fixed plate travel,
// a thousandth of max_displacement, else a ten-thousandth of the safety limit (the
// inner diameter): finer, since that limit lies far beyond the rupture that the
// force-displacement curve is for.
double default_history_every(const json& r) {
  // Deposition and oedometer: their length is not known before they run; a row
  // every millisecond (an oedometer to 60 % takes ~1.2 s at 0.05 m/s on sample 6).
  if (r.at("kind") == "deposition" || r.at("kind") == "oedometer") return 1e-3;
  if (r.at("kind") == "radial") {
    const json& p = r.at("radial");
    const double travel = p.contains("max_displacement")
                              ? p.at("max_displacement").get<double>() / 1000
                              : 2 * r.at("shell").at("inner_radius").get<double>() / 10000;
    return travel / p.at("plate_velocity").get<double>();
  }
  return r.at("duration").get<double>() / 1000;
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

namespace {
// The same bound for a document built elsewhere (the server parses its request
// body itself), checked without recursion.
void check_depth(const json& doc) {
  std::vector<std::pair<const json*, int>> stack{{&doc, 0}};
  while (!stack.empty()) {
    const auto [v, d] = stack.back();
    stack.pop_back();
    if (!v->is_structured()) continue;
    if (d >= kMaxDepth) fail("", kTooDeep);
    for (const json& child : *v) stack.emplace_back(&child, d + 1);
  }
}
}  // namespace

RunSpec parse_spec(const json& doc) {
  check_depth(doc);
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
  find_unrepresentable(doc, tokens, issues);
  std::set<std::string> unrepresentable;
  for (const SpecIssue& issue : issues) unrepresentable.insert(issue.pointer);
  for (SpecIssue& issue : spec_detail::validate_against_schema(kind, resolved)) {
    // "-inf must be > 0" adds nothing to "must be a finite number".
    if (!unrepresentable.count(issue.pointer)) issues.push_back(std::move(issue));
  }
  SemanticChecks(resolved, issues, &doc).run();

  if (!issues.empty()) {
    std::stable_sort(issues.begin(), issues.end(), [](const SpecIssue& a, const SpecIssue& b) {
      return pointer_less(a.pointer, b.pointer);
    });
    throw SpecError(std::move(issues));
  }

  json& output = resolved["output"];
  if (!output.contains("history_every")) output["history_every"] = default_history_every(resolved);

  RunSpec spec;
  fill_common(resolved, spec);
  if (kind == "scene") fill_scene(resolved, spec);
  if (kind == "radial") fill_radial(resolved, spec);
  if (kind == "deposition") fill_deposition(resolved, spec);
  if (kind == "oedometer") fill_oedometer(resolved, spec);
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
