#include "scene/records.hpp"

#include <algorithm>

#include "io/fragments.hpp"

namespace tube {

Snapshot take_snapshot(const World& w) {
  Snapshot s;
  s.time = w.time();
  s.step = w.step_count();
  const int n = w.body_count();
  s.position.reserve(n);
  for (int b = 0; b < n; ++b) {
    s.position.push_back(w.position(b));
    s.orientation.push_back(w.body_orientation(b));
    s.velocity.push_back(w.velocity(b));
    s.angular_velocity.push_back(w.angular_velocity(b));
    s.cluster.push_back(w.cluster(b));
  }
  if (!w.bonds().empty()) {
    std::vector<std::int8_t> state;
    state.reserve(w.bonds().size());
    for (const Bond& bd : w.bonds()) state.push_back(w.interfaces()[bd.iface].intact ? 1 : 0);
    s.bond_state = std::move(state);
  }
  Snapshot::Walls walls;
  for (const Wall& wl : w.walls()) {
    walls.position.push_back(wl.point);
    walls.velocity.push_back(wl.velocity);
    walls.force.push_back(wl.force);
  }
  s.walls = std::move(walls);
  return s;
}

std::vector<WallShape> wall_shapes(const World& w) {
  std::vector<WallShape> out;
  for (const Wall& wl : w.walls())
    out.push_back({wl.kind == Wall::Kind::cylinder, wl.normal, wl.axis, wl.radius});
  return out;
}

WallTable wall_table(const World& w, const WallMeshTopology& topo) {
  WallTable t;
  for (const Wall& wl : w.walls()) {
    t.names.push_back(wl.name);
    t.kind.push_back(wl.kind == Wall::Kind::cylinder ? 1 : 0);
    t.normal.push_back(wl.normal);
    t.axis.push_back(wl.axis);
    t.radius.push_back(wl.kind == Wall::Kind::cylinder ? wl.radius : 0.0);
  }
  t.triangles = topo.triangles;
  t.point_wall = topo.point_wall;
  return t;
}

std::vector<double> body_reach(const World& w) {
  std::vector<double> reach(w.shape_count(), 0.0);
  for (int k = 0; k < w.shape_count(); ++k) {
    const Shape& sh = w.shape(k);
    for (const Vec3& v : sh.vertices) reach[k] = std::max(reach[k], v.norm());
    reach[k] += sh.radius;
  }
  std::vector<double> out;
  out.reserve(w.body_count());
  for (int b = 0; b < w.body_count(); ++b) out.push_back(reach[w.body_shape(b)]);
  return out;
}

BondTable bond_table(const World& w) {
  BondTable t;
  for (const Bond& bd : w.bonds()) {
    const BondInterface& f = w.interfaces()[bd.iface];
    t.interface.push_back(bd.iface);
    t.body_a.push_back(f.a);
    t.body_b.push_back(f.b);
    t.vertex_a.push_back(bd.va - w.first_vertex(f.a));
    t.vertex_b.push_back(bd.vb - w.first_vertex(f.b));
    t.fI_star.push_back(f.fI_star);
    t.fII_star.push_back(f.fII_star);
  }
  return t;
}

BondBreak break_record(const World& w, const InterfaceBreak& e) {
  const BondInterface& f = w.interfaces()[e.iface];
  return {e.time, e.step, w.cluster(f.a), w.cluster_member(f.a), w.cluster_member(f.b),
          e.fI_ratio, e.fII_ratio};
}

BodyTable body_table(const World& w) {
  BodyTable t;
  for (int s = 0; s < w.shape_count(); ++s) {
    const Shape& sh = w.shape(s);
    t.shapes.push_back({sh.kind, sh.radius, sh.vertices, sh.faces});
  }
  for (int b = 0; b < w.body_count(); ++b) {
    t.mass.push_back(w.mass(b));
    t.volume.push_back(w.volume(b));
    t.inertia.push_back(w.principal_inertia(b));
    t.cluster.push_back(w.cluster(b));
    t.shape.push_back(w.body_shape(b));
  }
  return t;
}

SurfaceMesh surface_mesh(const World& w) {
  std::vector<Shape> shapes;
  for (int s = 0; s < w.shape_count(); ++s) shapes.push_back(w.shape(s));
  std::vector<int> body_shape;
  for (int b = 0; b < w.body_count(); ++b) body_shape.push_back(w.body_shape(b));
  return build_surface_mesh(shapes, body_shape);
}

MeshTable mesh_table(const SurfaceMesh& m, const World& w) {
  MeshTable t;
  t.triangles = m.triangles;
  t.point_body = m.point_body;
  t.point_vertex = m.point_vertex;
  t.body_points = m.body_points;
  t.first_point = m.first_point;
  t.point_cluster.reserve(m.point_body.size());
  for (const std::int32_t b : m.point_body) t.point_cluster.push_back(w.cluster(b));
  return t;
}

void add_derived_fields(Snapshot& s, const BondTable& bonds, const std::optional<SurfaceMesh>& mesh) {
  const std::vector<std::int8_t> none;
  const std::vector<std::int8_t>& state = s.bond_state ? *s.bond_state : none;
  s.fragment = fragment_labels(s.position.size(), bonds.body_a, bonds.body_b, state);
  s.broken = broken_flags(s.cluster, bonds.body_a, bonds.body_b, state);
  if (!mesh) return;
  Snapshot::Mesh m;
  place_surface_points(*mesh, s.position, s.orientation, s.velocity, s.angular_velocity, &m.points,
                       &m.velocity);
  m.fragment.reserve(mesh->point_body.size());
  m.broken.reserve(mesh->point_body.size());
  for (const std::int32_t b : mesh->point_body) {
    m.fragment.push_back(static_cast<std::int32_t>((*s.fragment)[b]));
    m.broken.push_back((*s.broken)[b]);
  }
  s.mesh = std::move(m);
}

}  // namespace tube
