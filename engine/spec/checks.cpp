// Step 4 of parse_spec() (parse.hpp): what a JSON Schema cannot check. 4a: numbers
// no double or int64 can hold; 4b: the semantic checks (unit quaternions and
// normals, unique wall names, indices in range, clusters, feasible box and shell
// geometry, a radial run's orientation and travel, presets, a fixed dt).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <optional>
#include <set>
#include <stdexcept>

#include "geometry/shape.hpp"
#include "spec/parse_steps.hpp"
#include "spec/run_kinds.hpp"
#include "spec/schema_store.hpp"

namespace tube::spec_detail {

namespace {

using nlohmann::json;

// |q| and |n| may differ from 1 by this much (rounding of hand-written values such
// as 0.7071068); the parsed vector is normalised exactly. (Messages say "1e-6".)
constexpr double kUnitTolerance = 1e-6;

// Each dimension of a shell sector's core (its inner face's width, its radial depth,
// its length) must exceed this fraction of the shell's size, max(R_ext, L / 2):
// a core thinner than that is a degenerate polyhedron that make_shell_sector (or
// its planarity and convexity checks, tolerance 1e-9 x size) refuses, and it would
// be no physical shell anyway.
constexpr double kShellMargin = 1e-6;

// ---------------------------------------------------------------------------
// Step 4b: checks a schema cannot express. They run on the defaulted document
// even when the schema found problems (so that one round trip reports
// everything), hence every accessor is defensive and a check is skipped when a
// value it needs already has an issue.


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
    check_ignored_friction();
    check_time();
  }

 private:
  // contact.friction is the friction between bodies of a scene and a radial run.
  // A deposition falls with deposition.friction and an oedometer compresses with
  // oedometer.friction, so there a value of it would change nothing: refused,
  // naming the key that does. Its default is let through: a resolved spec (every
  // default written out) must parse to itself.
  void check_ignored_friction() {
    if (!given_) return;
    const json* c = child(*given_, "contact");
    const json* mu = c ? child(*c, "friction") : nullptr;
    const RunKindInfo* kind = kind_of_doc();
    if (!mu || !kind) return;
    if (const KindSchema* schema = find_kind_schema(kind->name)) {
      const json* node = schema_node_at(schema->doc, {"contact", "friction"});
      const json* def = node ? child(*node, "default") : nullptr;
      if (def && *def == *mu) return;
    }
    if (kind->id == RunKind::deposition) {
      add("/contact/friction",
          "a deposition's shells fall with deposition.friction (and deposition.wall_friction "
          "against the walls): contact.friction would change nothing; set deposition.friction");
    } else if (kind->id == RunKind::oedometer) {
      add("/contact/friction",
          "an oedometer compresses with oedometer.friction (an inline deposition falls with "
          "oedometer.sample.deposition.friction): contact.friction would change nothing; set "
          "oedometer.friction");
    }
  }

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

  // The document's run kind, or nullptr when "kind" is missing or names none.
  const RunKindInfo* kind_of_doc() const {
    const json* kind = child(doc_, "kind");
    return kind && kind->is_string() ? find_run_kind(kind->get<std::string>()) : nullptr;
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
    const RunKindInfo* kind = kind_of_doc();
    if (!kind) return;
    const json* group = nullptr;
    std::string at;
    switch (kind->id) {
      case RunKind::deposition:
        group = child(doc_, "deposition");
        at = "/deposition";
        break;
      case RunKind::oedometer: {
        const json* o = child(doc_, "oedometer");
        const json* sample = o ? child(*o, "sample") : nullptr;
        group = sample ? child(*sample, "deposition") : nullptr;
        at = "/oedometer/sample/deposition";
        break;
      }
      case RunKind::radial:
      case RunKind::scene:
        return;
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
    const RunKindInfo* kind = kind_of_doc();
    const json* radial = child(doc_, "radial");
    if (!kind || kind->id != RunKind::radial || !radial) return;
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

}  // namespace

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

void check_semantics(const json& resolved, const json& given, std::vector<SpecIssue>& issues) {
  SemanticChecks(resolved, issues, &given).run();
}

}  // namespace tube::spec_detail
