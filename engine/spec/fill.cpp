// Step 5 of parse_spec() (parse.hpp): the valid, complete document to a RunSpec,
// and the defaults of output.history_every that depend on other values.
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "spec/parse_steps.hpp"

namespace tube::spec_detail {

namespace {

using nlohmann::json;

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
  spec.kind = find_run_kind(r.at("kind").get<std::string>())->id;  // checked_kind() found it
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
  spec.bond.tangential_damping = b.at("tangential_damping").get<bool>();
  spec.bond.yield_on_total_force = b.at("yield_on_total_force").get<bool>();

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
  out.seating_window_mean = d.at("seating_test").get<std::string>() == "window_mean";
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

}  // namespace

// output.history_every when absent: the defaults that depend on other values, so
// the schema can only describe them (defs.schema.json). A scene: a thousand rows
// over its duration. A radial run has no duration: rows at a fixed plate travel,
// a thousandth of max_displacement, else a ten-thousandth of the safety limit (the
// inner diameter): finer, since that limit lies far beyond the rupture that the
// force-displacement curve is for.
double default_history_every(const json& r) {
  // Deposition and oedometer: their length is not known before they run; a row
  // every millisecond (an oedometer to 60 % takes ~1.2 s at 0.05 m/s on sample 6).
  switch (find_run_kind(r.at("kind").get<std::string>())->id) {
    case RunKind::deposition:
    case RunKind::oedometer:
      return 1e-3;
    case RunKind::radial: {
      const json& p = r.at("radial");
      const double travel = p.contains("max_displacement")
                                ? p.at("max_displacement").get<double>() / 1000
                                : 2 * r.at("shell").at("inner_radius").get<double>() / 10000;
      return travel / p.at("plate_velocity").get<double>();
    }
    case RunKind::scene:
      break;
  }
  return r.at("duration").get<double>() / 1000;
}

RunSpec fill_run_spec(const json& resolved) {
  RunSpec spec;
  fill_common(resolved, spec);
  switch (spec.kind) {
    case RunKind::scene: fill_scene(resolved, spec); break;
    case RunKind::radial: fill_radial(resolved, spec); break;
    case RunKind::deposition: fill_deposition(resolved, spec); break;
    case RunKind::oedometer: fill_oedometer(resolved, spec); break;
  }
  return spec;
}

}  // namespace tube::spec_detail
