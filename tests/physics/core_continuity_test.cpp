// Continuity of the contact model across feature switches.
//
// Two rounded bodies interact through the overlap of their swept (rounded)
// cores. As a configuration changes by an infinitesimal amount, the overlap and
// the force must change by an infinitesimal amount too: the sub-element
// decomposition (vertex-face, vertex-edge, vertex-vertex, edge-edge) is a
// bookkeeping device, and switching from one sub-element pair to another must
// not create or remove force. A discontinuity shows up as energy created from
// nothing in a frictionless, undamped collision (core_energy_test.cpp,
// FrictionlessBoxGasConservesEnergy).
//
// Each test builds one configuration at a small parameter +eps and one at -eps
// on either side of a switch, computes the forces with World::prepare(), and
// compares the elastic energy and the contact force: they must agree to 1e-3
// (the geometric change itself is O(eps^2) ~ 1e-8 relative here).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::rel_err;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kKn = 5.5e6;

struct Probe {
  double elastic = 0;
  Vec3 force = Vec3::Zero();
  ContactCounts counts;
};

// Box A fixed (driven) at the origin, size (0.04, 0.02, 0.02), r = 1 mm: its core
// edge "top-front" runs along x at y = z = 9 mm. A corner V of a free box B sits
// at overlap delta above the middle of that edge, along the bisector
// n = (0, 1, 1)/sqrt(2) of the edge's normal cone, so V's closest point on A is
// inside the edge (a vertex-edge contact). One edge E_B of B leaves V along
// d = (0, 1, -1)/sqrt(2) (perpendicular to A's edge and to n) and B is turned by
// beta = 0.5 rad about d so that -n is strictly inside E_B's normal cone; B's other
// two edges at V rise away from A. Finally B is tilted by eps about the x axis
// through V: eps > 0 lifts E_B away from A (its closest point to A's edge stays at
// V: only the vertex-edge contact), eps < 0 dips it (the closest point moves
// inside E_B by h sin|eps|, h = 2 r - delta: the edge-edge pair becomes valid).
// Either way the two rounded bodies overlap by delta, up to h eps^2 / 2 = 1e-11 m
// (1e-6 delta), so the force must be k_n delta on both sides.
Probe vertex_edge_vs_edge_edge(double eps) {
  WorldSettings s = phys::base_settings(kKn, 1e-7);
  TestWorld w(s);
  const double r = 0.001, delta = 1e-5, h = 2 * r - delta;
  const int sa = w.add_shape(make_box(Vec3(0.04, 0.02, 0.02), r));
  w.add_body(sa, 2000, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), true);
  const Vec3 x = Vec3::UnitX();
  const Vec3 n = Vec3(0, 1, 1).normalized(), d = Vec3(0, 1, -1).normalized();
  const Vec3 V = Vec3(0, 0.009, 0.009) + h * n;
  const double beta = 0.5;
  Mat3 R0;
  R0.col(0) = d;
  R0.col(1) = -std::cos(beta) * x + std::sin(beta) * n;
  R0.col(2) = std::cos(beta) * n + std::sin(beta) * x;  // = col(0) x col(1)
  const Mat3 R = Eigen::AngleAxisd(eps, x).toRotationMatrix() * R0;
  const Vec3 size_b(0.02, 0.016, 0.012);
  const Vec3 e = 0.5 * size_b - Vec3::Constant(r);  // core half extents
  const int sb = w.add_shape(make_box(size_b, r));
  const int b = w.add_body(sb, 2000, V + R * e, Quat(R), Vec3::Zero(), Vec3::Zero(), false);
  w.prepare();
  Probe p;
  p.elastic = w.elastic_energy();
  p.force = w.contact_force(b);
  p.counts = w.contact_counts();
  return p;
}

using Continuity = phys::PhysicsTest;

// Regression test (a bug found and fixed in issue 2): a vertex contact (vertex V of body i, closest feature
// edge e_j of body j) and an edge contact (e_i incident to V, e_j) are both
// counted when e_i's closest point to e_j lies just inside e_i: the same overlap
// is counted twice, so the force and the spring energy double in a step
// (engine/world/contacts.cpp, compute_contact_forces: the vertex-contact loop
// and the edge-contact loop of a pair are independent).
TEST_F(Continuity, VertexEdgeToEdgeEdgeSwitch) {
  const double eps = 1e-4;
  const Probe up = vertex_edge_vs_edge_edge(+eps);
  const Probe down = vertex_edge_vs_edge_edge(-eps);
  const double delta = 1e-5;
  std::printf("VE/EE switch: eps>0: E_el %.6e J, |F| %.6f N (VE %lld, EE %lld); eps<0: E_el "
              "%.6e J, |F| %.6f N (VE %lld, EE %lld); k delta = %.6f N\n",
              up.elastic, up.force.norm(), static_cast<long long>(up.counts.active_ve),
              static_cast<long long>(up.counts.active_ee), down.elastic, down.force.norm(),
              static_cast<long long>(down.counts.active_ve),
              static_cast<long long>(down.counts.active_ee), kKn * delta);
  // The set-up itself: one vertex-edge contact on the lifted side, force k delta.
  EXPECT_EQ(up.counts.active_ve, 1);
  EXPECT_EQ(up.counts.active_ee, 0);
  EXPECT_LT(rel_err(up.force.norm(), kKn * delta), 1e-3);
  // Continuity across the switch.
  EXPECT_LT(rel_err(down.elastic, up.elastic), 1e-3);
  EXPECT_LT((down.force - up.force).norm(), 1e-3 * up.force.norm());
}

// A sphere (one vertex) of radius R pressed by delta onto box A (fixed), with its
// centre at core_point + (r + R - delta) dir: the closest point of A's core is
// core_point when dir is in its normal cone. Exactly one contact, force k delta,
// whichever feature of A carries it. sphere_first: add the sphere as body 0.
Probe sphere_on_box(const Vec3& core_point, const Vec3& dir, bool sphere_first = false) {
  WorldSettings s = phys::base_settings(kKn, 1e-7);
  TestWorld w(s);
  const double r = 0.001, R = 0.003, delta = 1e-5;
  const int sa = w.add_shape(make_box(Vec3(0.04, 0.02, 0.02), r));
  const int ss = w.add_shape(make_sphere(R));
  const Vec3 c = core_point + (r + R - delta) * dir.normalized();
  auto add_box = [&] {
    w.add_body(sa, 2000, Vec3::Zero(), Quat::Identity(), Vec3::Zero(), Vec3::Zero(), true);
  };
  int b;
  if (sphere_first) {
    b = phys::add_free_body(w, ss, 2000, c);
    add_box();
  } else {
    add_box();
    b = phys::add_free_body(w, ss, 2000, c);
  }
  w.prepare();
  Probe p;
  p.elastic = w.elastic_energy();
  p.force = w.contact_force(b);
  p.counts = w.contact_counts();
  return p;
}

void print_probe(const char* what, const Probe& p) {
  std::printf("%s: E_el %.6e J (1/2 k delta^2 = %.6e), |F| %.6f N (k delta = %.6f): VV %lld VE "
              "%lld VF %lld EE %lld\n",
              what, p.elastic, 0.5 * kKn * 1e-10, p.force.norm(), kKn * 1e-5,
              static_cast<long long>(p.counts.active_vv), static_cast<long long>(p.counts.active_ve),
              static_cast<long long>(p.counts.active_vf), static_cast<long long>(p.counts.active_ee));
}

// One contact of overlap delta: spring energy 1/2 k delta^2, force k delta (1e-6).
void expect_single_contact(const Probe& p) {
  EXPECT_LT(rel_err(p.elastic, 0.5 * kKn * 1e-10), 1e-6);
  EXPECT_LT(rel_err(p.force.norm(), kKn * 1e-5), 1e-6);
}

TEST_F(Continuity, VertexFaceToVertexEdgeSwitch) {
  // Top face z = 9 mm of A's core ends at y = 9 mm (the top-front edge). Straight
  // above the face a hair inside the edge (vertex-face), and on the edge with the
  // direction turned a hair outward (vertex-edge).
  const double eps = 1e-7;
  const Probe face = sphere_on_box(Vec3(0, 0.009 - eps, 0.009), Vec3::UnitZ());
  const Probe edge = sphere_on_box(Vec3(0, 0.009, 0.009), Vec3(0, 1e-5, 1));
  print_probe("VF side", face);
  print_probe("VE side", edge);
  EXPECT_EQ(face.counts.active_vf, 1);
  EXPECT_EQ(edge.counts.active_ve, 1);
  expect_single_contact(face);
  expect_single_contact(edge);
}

// Regression test (a bug found and fixed in issue 2): the vertex-vertex pair (corner V of the box, centre C of
// the sphere) is counted from the body of lower index whenever the two vertex
// spheres overlap, even when C's closest feature on the box is not V but the
// edge or the face next to it, which C's own vertex contact already counts. Near
// a corner the same overlap is then counted twice, and only when the box comes
// first in the body list: the result depends on the body order.
// (engine/world/contacts.cpp, compute_contact_forces, the "counted once, from the
// body of lower index" test: it must also require that the pair is mutual.)
//
TEST_F(Continuity, VertexVertexCountedOnceNearACorner) {
  // The top-front edge of A's core ends at the corner (19, 9, 9) mm. Sphere on the
  // edge eps before the corner (closest feature: the edge), past the corner
  // (closest feature: the corner vertex), and on the top face near the corner.
  const double eps = 1e-7;
  const Vec3 corner(0.019, 0.009, 0.009);
  struct Case {
    const char* what;
    Vec3 point, dir;
  } cases[] = {{"edge near corner", corner - Vec3(eps, 0, 0), Vec3(0, 1, 1)},
               {"past the corner", corner, Vec3(1e-5, 1, 1)},
               {"face near corner", corner - Vec3(1e-4, 1e-4, 0), Vec3::UnitZ()}};
  for (const Case& c : cases) {
    for (bool sphere_first : {true, false}) {
      const Probe p = sphere_on_box(c.point, c.dir, sphere_first);
      const std::string what = std::string(c.what) + (sphere_first ? ", sphere first" : ", box first");
      print_probe(what.c_str(), p);
      SCOPED_TRACE(what);
      expect_single_contact(p);
    }
  }
}

}  // namespace
}  // namespace tube
