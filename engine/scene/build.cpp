#include "scene/build.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <tuple>
#include <stdexcept>

#include "scene/shells.hpp"
#include "spec/spec_error.hpp"

namespace tube {

WorldSettings world_settings(const RunSpec& spec) {
  WorldSettings w;
  w.kn = spec.contact.kn;
  w.kt = spec.contact.kt;
  w.friction = spec.contact.friction;
  w.wall_friction = spec.contact.wall_friction;
  w.normal_damping = spec.contact.normal_damping;
  w.max_overlap_fraction = spec.contact.max_overlap;
  if (spec.contact.neighbor_skin) w.neighbor_skin = *spec.contact.neighbor_skin;
  w.numerical_damping = spec.time.numerical_damping;
  switch (spec.kind) {
    case RunKind::radial: w.gravity = spec.radial.gravity; break;
    case RunKind::deposition: w.gravity = spec.deposition.gravity; break;
    case RunKind::oedometer: w.gravity = spec.oedometer.gravity; break;
    case RunKind::scene: w.gravity = spec.scene.gravity; break;
  }
  w.kI = spec.bond.kI;
  w.kII = spec.bond.kII;
  w.q = spec.bond.q;
  w.bond_tangential_damping = spec.bond.tangential_damping;
  w.bond_yield_on_total_force = spec.bond.yield_on_total_force;
  w.dt = spec.time.dt.value_or(0.0);  // 0: chosen from the estimate (choose_time_step)
  return w;
}

Shape make_shape(const ShapeSpec& s, const ShellGeometry& shell) {
  switch (s.kind) {
    case ShapeSpec::Kind::sphere:
      return make_sphere(s.radius);
    case ShapeSpec::Kind::box:
      return make_box(s.size, s.rounding_radius);
    case ShapeSpec::Kind::shell_sector:
      return make_shell_sector(shell);
    case ShapeSpec::Kind::polyhedron:
      return make_convex_polyhedron(s.vertices, s.faces, s.rounding_radius);
  }
  throw std::logic_error("unhandled shape kind");
}

namespace {
const char* shape_key(ShapeSpec::Kind k) {
  switch (k) {
    case ShapeSpec::Kind::sphere: return "sphere";
    case ShapeSpec::Kind::box: return "box";
    case ShapeSpec::Kind::shell_sector: return "shell_sector";
    case ShapeSpec::Kind::polyhedron: return "polyhedron";
  }
  return "?";
}
}  // namespace

namespace {
// Where a body comes from in the spec: /bodies/i, or /shells/k for a sector of
// the k-th shell (sectors follow the bodies), or /radial for the radial run.
std::string body_pointer(const RunSpec& spec, int b) {
  if (spec.kind == RunKind::radial) return "/radial";
  const int nb = static_cast<int>(spec.scene.bodies.size());
  if (b < nb) return "/bodies/" + std::to_string(b) + "/position";
  return "/shells/" + std::to_string((b - nb) / std::max(1, spec.shell.sectors)) + "/position";
}
}  // namespace

void check_initial_overlaps(const RunSpec& spec, World& w, std::vector<SpecIssue>& issues) {
  // Bodies must not start inside each other or a wall (relative tolerance: a
  // billionth of the rounding radius, so exact touching is allowed).
  // One error per overlapping pair (its deepest overlap), in pair order.
  auto overlaps = w.initial_overlaps(1e-9);
  std::sort(overlaps.begin(), overlaps.end(), [](const World::Overlap& x, const World::Overlap& y) {
    return std::tie(x.body_a, x.body_b) < std::tie(y.body_a, y.body_b);
  });
  size_t reported = 0;
  for (size_t k = 0; k < overlaps.size();) {
    const World::Overlap o = overlaps[k];
    double deepest = o.overlap;
    for (; k < overlaps.size() && overlaps[k].body_a == o.body_a && overlaps[k].body_b == o.body_b; ++k)
      deepest = std::max(deepest, overlaps[k].overlap);
    if (++reported > 20) continue;  // enough to see the pattern
    std::ostringstream os;
    if (o.body_b >= 0) {
      os << "body " << o.body_b << " overlaps body " << o.body_a << " by " << deepest
         << " m at the start";
      issues.push_back({body_pointer(spec, o.body_b), os.str()});
    } else {
      const int wi = -1 - o.body_b;
      os << "body " << o.body_a << " overlaps wall '" << w.walls()[wi].name << "' by "
         << deepest << " m at the start";
      issues.push_back({body_pointer(spec, o.body_a), os.str()});
    }
  }
  if (reported > 20) {
    issues.push_back({spec.kind == RunKind::radial ? "/radial" : "/bodies",
                      std::to_string(reported) + " overlapping pairs in all (20 listed)"});
  }
}

void choose_time_step(const RunSpec& spec, BuiltScene& out, std::vector<SpecIssue>& issues) {
  World& w = *out.world;
  out.estimate = w.time_step_estimate();
  out.dt_critical = out.estimate.dt;
  if (spec.time.dt) {
    if (*spec.time.dt > out.dt_critical) {
      std::ostringstream os;
      os << "time step " << *spec.time.dt << " s is above the stability estimate "
         << out.dt_critical << " s (2 / omega_max from the stiffnesses and masses)";
      issues.push_back({"/time/dt", os.str()});
    }
  } else {
    out.dt_from_estimate = true;
    StepParams p = w.params();
    p.dt = std::isfinite(out.dt_critical) ? spec.time.dt_fraction * out.dt_critical : 1e-6;
    // Adaptive: the step above is only a fallback; prepare() and every step
    // re-choose it (World::choose_adaptive_dt).
    if (spec.time.adaptive) p.adaptive_dt_fraction = spec.time.dt_fraction;
    w.set_params(p);
  }
}

BuiltScene build_scene(const RunSpec& spec) {
  BuiltScene out;
  std::vector<SpecIssue> issues;
  // The time step is given (spec.time.dt, checked against the estimate below)
  // or chosen from the estimate (choose_time_step); until then it is 0.
  out.world = std::make_unique<World>(world_settings(spec));
  World& w = *out.world;

  // One shape per distinct body shape spec would save memory; bodies of the same
  // spec share a shape. Shell sectors all share one.
  int sector_shape = -1;
  for (size_t i = 0; i < spec.scene.bodies.size(); ++i) {
    const BodySpec& b = spec.scene.bodies[i];
    const std::string ptr = "/bodies/" + std::to_string(i);
    int s = -1;
    try {
      if (b.shape.kind == ShapeSpec::Kind::shell_sector) {
        if (sector_shape < 0) sector_shape = w.add_shape(make_shape(b.shape, spec.shell));
        s = sector_shape;
      } else {
        s = w.add_shape(make_shape(b.shape, spec.shell));
      }
    } catch (const std::invalid_argument& e) {
      const std::string where = b.shape.kind == ShapeSpec::Kind::shell_sector
                                    ? std::string("/shell")
                                    : ptr + "/shape/" + shape_key(b.shape.kind);
      issues.push_back({where, e.what()});
      continue;
    }
    const int id = w.add_body(s, b.density, b.position, b.orientation, b.velocity,
                              b.angular_velocity, b.driven);
    if (b.driven) out.driven_bodies.push_back(id);
  }
  for (const WallSpec& ws_ : spec.scene.walls) {
    Wall wall;
    wall.kind = ws_.kind == WallSpec::Kind::plane ? Wall::Kind::plane : Wall::Kind::cylinder;
    wall.name = ws_.name;
    wall.point = ws_.point;
    wall.normal = ws_.normal;
    wall.axis = ws_.axis;
    wall.radius = ws_.radius;
    wall.velocity = ws_.velocity;
    w.add_wall(wall);
  }
  if (!issues.empty()) throw SpecError(issues);

  // Clusters: every touching vertex pair of two of its bodies is bonded.
  StrengthSampler strengths(spec.bond, spec.seed);
  int cluster = 0;
  for (size_t c = 0; c < spec.scene.clusters.size(); ++c, ++cluster) {
    const std::vector<int>& m = spec.scene.clusters[c].bodies;
    for (size_t k = 0; k < m.size(); ++k) w.set_cluster(m[k], cluster, static_cast<int>(k));
    std::vector<int> root(m.size());
    for (size_t k = 0; k < m.size(); ++k) root[k] = static_cast<int>(k);
    auto find = [&](int x) {
      while (root[x] != x) x = root[x] = root[root[x]];
      return x;
    };
    for (size_t p = 0; p < m.size(); ++p) {
      for (size_t q = p + 1; q < m.size(); ++q) {
        const double fI = strengths.next_fI();
        if (w.add_interface(m[p], m[q], fI, strengths.fII()) >= 0)
          root[find(static_cast<int>(q))] = find(static_cast<int>(p));
      }
    }
    for (size_t k = 1; k < m.size(); ++k) {
      if (find(static_cast<int>(k)) != find(0)) {
        issues.push_back({"/clusters/" + std::to_string(c) + "/bodies/" + std::to_string(k),
                          "body " + std::to_string(m[k]) +
                              " is not glued to the cluster's first body: no chain of vertex "
                              "pairs whose spheres touch (centre distance r_a + r_b) joins them"});
      }
    }
  }
  // Whole shells, after the bodies.
  for (size_t i = 0; i < spec.scene.shells.size(); ++i, ++cluster) {
    const ShellSpec& sh = spec.scene.shells[i];
    if (sector_shape < 0) {
      try {
        sector_shape = w.add_shape(make_shell_sector(spec.shell));
      } catch (const std::invalid_argument& e) {
        issues.push_back({"/shell", e.what()});
        break;
      }
    }
    add_shell(w, sector_shape, spec.shell.sectors, spec.shell_density, sh.position,
              sh.orientation, sh.velocity, sh.angular_velocity, cluster, strengths);
  }
  if (!issues.empty()) throw SpecError(issues);

  check_initial_overlaps(spec, w, issues);
  choose_time_step(spec, out, issues);
  if (!issues.empty()) throw SpecError(issues);
  return out;
}

}  // namespace tube
