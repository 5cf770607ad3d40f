// The Verlet neighbour list must be invisible to the physics:
//
// 1. Tangential history survives rebuilds. A box sticks on an inclined plane
//    (theta = 0.8 atan(mu)), its tangential springs loaded with m g sin(theta) in
//    total; the plane (and the box with it, by giving the box the same initial
//    velocity: Galilean invariance) moves slowly along the slope, so the list is
//    rebuilt again and again (skin 1 um) while nothing physical changes. The
//    friction force the box exerts on the plane must be continuous across every
//    rebuild: if a rebuild dropped the history, the spring would restart from 0,
//    a jump of m g sin(theta) (~2e-2 N here); we require < 1e-9 N, the level of the
//    settled state's step-to-step changes.
//
// 2. No contact is ever missed. Two spheres approach at 2 m/s with a 10 um skin:
//    they close 6 um per step, so they cross the skin in under 2 steps and the
//    list is rebuilt almost every step during the approach. The collision must
//    still happen in full: undamped, restitution 1 to 1e-3, and the contact lasts
//    pi sqrt(m_eff / k_n) to 2 dt.
//
// 3. The list holds every feature pair within reach. Sixty bodies of five kinds
//    (shell sectors, boxes, thin plates, spheres, tetrahedra) at random poses in
//    a 3.6 cm cube, lists built with a large and a small skin, against a brute-force
//    enumeration over every vertex, face and edge: a vertex is listed against a
//    body exactly when a face or edge (a vertex, for a sphere) of that body lies
//    within r_a + r_b + skin, with exactly those candidates; every edge pair whose
//    closest points are inside both segments and within reach is listed, and no
//    listed edge pair is out of reach. The culling by bounding spheres and by the
//    cores' capsules may only skip work, never a feature.
//
// 4. Work saved must not change a bit. A rebuild lists anew only the bodies
//    that have moved (more than WorldSettings::relist_fraction x the skin), the
//    others keeping their contacts; and a listed contact found apart by a gap g
//    sleeps (is not evaluated) until its bodies may have moved g towards each
//    other (WorldSettings::contact_sleep). Scene: 216 bodies in a box,
//    converging on its centre at up to 2 m/s (some 140 collisions), one in eight
//    flying at 3 m/s, and 18 spinning bonded pairs whose weak interfaces all
//    break (a break lists its two bodies anew). State hashes every 100 steps
//    over 3000 steps must equal those of full rebuilds with every listed contact
//    evaluated, for partial rebuilds (0.25, 0.45), for sleep, and for both, with
//    the same breaks; the partial runs must list anew fewer than 4/5 of the
//    bodies per rebuild, the sleeping ones evaluate under 2/3 of the contacts
//    evaluated without sleep (pairs that a face separates are skipped in both).
//
// 5. Sleep counts rotation. Sixteen needles spinning at ~1000 rad/s strike
//    spheres with their tips while their centres hardly move; the sleeping run
//    must give the awake run's hashes (every 100 steps over 4000). With the
//    rotation chord left out of World::step_motion the hashes part at block 13
//    and 219 fewer contact-steps are found (checked by hand, 2026-12-18).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "collision/distance.hpp"

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;
using phys::kPi;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new phys::SerialScenes);

constexpr double kRho = 2000;
constexpr double kKn = 5.5e6;
constexpr double kG = 9.81;

using Neighbor = phys::PhysicsTest;

TEST_F(Neighbor, TangentialHistorySurvivesRebuilds) {
  const double mu = 0.3, theta = 0.8 * std::atan(mu), dt = 5e-7;
  WorldSettings s = phys::base_settings(kKn, dt);
  s.gravity = Vec3(0, 0, -kG);
  s.wall_friction = mu;
  s.normal_damping = 0.5;
  s.neighbor_skin = 1e-6;
  TestWorld w(s);
  const Quat q(Eigen::AngleAxisd(theta, Vec3::UnitY()));
  const Vec3 n = q * Vec3::UnitZ(), down = q * Vec3::UnitX();
  const Vec3 V = 2e-3 * down;  // slope velocity along itself (m/s)
  Wall slope = phys::plane_wall("slope", Vec3::Zero(), n);
  slope.velocity = V;
  w.add_wall(slope);
  const Vec3 size(0.02, 0.02, 0.01);
  const double r = 0.001;
  const int b = w.add_body(w.add_shape(make_box(size, r)), kRho, (0.5 * size.z()) * n, q, V,
                           Vec3::Zero(), false);
  // Settle (see core_slope_test.cpp: stuck and at rest relative to the plane
  // after ~5 ms), then watch 10 ms more: the box and the plane move 2 x 2e-3 m/s
  // x dt = 2e-9 m of list motion per step, a rebuild every ~500 steps.
  w.run(10000);
  ASSERT_EQ(w.stats().active_contacts, 4);
  const double m = w.mass(b);
  const double ft_expected = m * kG * std::sin(theta);
  Vec3 f_prev = w.walls()[0].force;
  std::int64_t rebuilds_prev = w.stats().rebuilds;
  const std::int64_t rebuilds0 = rebuilds_prev;
  double max_jump_rebuild = 0, max_jump_other = 0;
  int rebuild_steps = 0;
  for (int k = 0; k < 20000; ++k) {
    w.step();
    const Vec3 f = w.walls()[0].force;
    const double jump = (f - f_prev).norm();
    if (w.stats().rebuilds != rebuilds_prev) {
      ++rebuild_steps;
      max_jump_rebuild = std::max(max_jump_rebuild, jump);
    } else {
      max_jump_other = std::max(max_jump_other, jump);
    }
    f_prev = f;
    rebuilds_prev = w.stats().rebuilds;
  }
  const Vec3 f = w.walls()[0].force;
  std::printf("history: %d rebuilds in 20000 steps, friction force %.9f N (m g sin %.9f), "
              "max step jump at rebuilds %.3e N, elsewhere %.3e N, box moved %.4e m (plane %.4e)\n",
              rebuild_steps, f.dot(down), ft_expected, max_jump_rebuild, max_jump_other,
              (w.position(b) - 0.5 * size.z() * n).dot(down), w.walls()[0].point.dot(down));
  EXPECT_GT(w.stats().rebuilds - rebuilds0, 20);
  EXPECT_LT(max_jump_rebuild, 1e-9);
  EXPECT_LT(phys::rel_err(f.dot(down), ft_expected), 1e-6);
  // It rode along: still stuck to the moving plane.
  EXPECT_LT((w.velocity(b) - V).norm(), 1e-9);
  EXPECT_EQ(w.stats().active_contacts, 4);
}

TEST_F(Neighbor, FastApproachNeverMissesTheContact) {
  const double R = 0.01, kn = 5.5e4, v = 1.0;
  WorldSettings s = phys::base_settings(kn, 3e-6);
  s.neighbor_skin = 1e-5;
  TestWorld w(s);
  const int sh = w.add_shape(make_sphere(R));
  const double gap = 1e-3;  // ~170 steps of approach, ~100 skins
  const int a = phys::add_free_body(w, sh, kRho, Vec3(-R - gap / 2, 0, 0), Vec3(v, 0, 0));
  const int b = phys::add_free_body(w, sh, kRho, Vec3(R + gap / 2, 0, 0), Vec3(-v, 0, 0));
  const double meff = 0.5 * w.mass(a);
  const double tc = kPi * std::sqrt(meff / kn);
  std::int64_t active_steps = 0;
  bool touched = false;
  std::int64_t rebuilds_before_contact = 0;
  for (int n = 0; n < 2000; ++n) {
    w.step();
    if (w.stats().active_contacts > 0) {
      if (!touched) rebuilds_before_contact = w.stats().rebuilds;
      touched = true;
      ++active_steps;
    } else if (touched) {
      break;
    }
  }
  ASSERT_TRUE(touched);
  const double e = (w.velocity(b).x() - w.velocity(a).x()) / (2 * v);
  std::printf("fast approach: %lld rebuilds before contact, duration %.4e s (analytic %.4e), "
              "e %.6f\n",
              static_cast<long long>(rebuilds_before_contact), active_steps * s.dt, tc, e);
  EXPECT_GT(rebuilds_before_contact, 50);
  EXPECT_NEAR(e, 1.0, 1e-3);
  EXPECT_NEAR(active_steps * s.dt, tc, 2 * s.dt);
}

// World-frame core of every body, from its public pose: vertices, edges and
// faces with the global numbering the World uses (bodies in order).
struct WorldCores {
  std::vector<std::vector<Vec3>> v;  // per body
  std::vector<int> voff, eoff;
};

WorldCores world_cores(const World& w) {
  WorldCores c;
  int nv = 0, ne = 0;
  for (int b = 0; b < w.body_count(); ++b) {
    const Shape& sh = w.shape(w.body_shape(b));
    std::vector<Vec3> pts;
    for (const Vec3& p : sh.vertices) pts.push_back(w.position(b) + w.body_orientation(b) * p);
    c.v.push_back(pts);
    c.voff.push_back(nv);
    c.eoff.push_back(ne);
    nv += static_cast<int>(sh.vertices.size());
    ne += static_cast<int>(sh.edges.size());
  }
  return c;
}

void check_list_against_brute_force(double skin, std::uint32_t seed) {
  WorldSettings s = phys::base_settings(kKn, 1e-7);
  s.neighbor_skin = skin;
  TestWorld w(s);
  // 60 bodies at random poses in a 36 mm box interpenetrate deeply (the fixture
  // reports excessive overlaps at step 0): this checks the neighbour list only.
  w.expect_problems("random poses overlap on purpose: the list is checked, not the contact response");
  ShellGeometry g;
  const int sector = w.add_shape(make_shell_sector(g));
  const int box = w.add_shape(make_box(Vec3(0.012, 0.008, 0.005), 0.0008));
  const int plate = w.add_shape(make_box(Vec3(0.02, 0.015, 0.0012), 0.0005));
  const int sphere = w.add_shape(make_sphere(0.003));
  const int tet = w.add_shape(make_convex_polyhedron(
      {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0, 0.01, 0), Vec3(0, 0, 0.01)},
      {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}}, 0.0005));
  const int kinds[] = {sector, sector, sector, sector, sector, sector, box, plate, sphere, tet};
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.018, 0.018), a(-1, 1);
  for (int k = 0; k < 60; ++k) {
    Quat q(a(rng), a(rng), a(rng), a(rng));
    q.normalize();
    w.add_body(kinds[k % 10], kRho, Vec3(u(rng), u(rng), u(rng)), q, Vec3::Zero(), Vec3::Zero(),
               false);
  }
  w.prepare();
  const WorldCores c = world_cores(w);
  const int n = w.body_count();

  // Brute force, vertex contacts: (vertex, other body) -> (faces, edges) within reach.
  std::map<std::pair<int, int>, std::pair<int, int>> want_v;
  std::set<std::pair<int, int>> must_e, may_e;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const Shape& si = w.shape(w.body_shape(i));
      const Shape& sj = w.shape(w.body_shape(j));
      const double cut = si.radius + sj.radius + skin, cut2 = cut * cut;
      for (size_t k = 0; k < si.vertices.size(); ++k) {
        const Vec3& p = c.v[i][k];
        int nf = 0, ned = 0;
        for (size_t f = 0; f < sj.faces.size(); ++f) {
          std::vector<Vec3> poly;
          for (int vi : sj.faces[f]) poly.push_back(c.v[j][vi]);
          std::vector<int> idx(poly.size());
          for (size_t m = 0; m < idx.size(); ++m) idx[m] = static_cast<int>(m);
          const Vec3 nrm = w.body_orientation(j) * sj.face_normals[f];
          if (point_polygon_dist2(p, poly.data(), idx.data(), static_cast<int>(idx.size()), nrm) < cut2)
            ++nf;
        }
        for (const auto& e : sj.edges)
          if (point_segment_dist2(p, c.v[j][e[0]], c.v[j][e[1]]) < cut2) ++ned;
        if (sj.edges.empty())
          for (const Vec3& q : c.v[j])
            if ((q - p).squaredNorm() < cut2) ++ned;
        if (nf + ned > 0) want_v[{c.voff[i] + static_cast<int>(k), j}] = {nf, ned};
      }
      if (j < i) continue;
      for (size_t ea = 0; ea < si.edges.size(); ++ea)
        for (size_t eb = 0; eb < sj.edges.size(); ++eb) {
          const Vec3 &a0 = c.v[i][si.edges[ea][0]], &a1 = c.v[i][si.edges[ea][1]];
          const Vec3 &b0 = c.v[j][sj.edges[eb][0]], &b1 = c.v[j][sj.edges[eb][1]];
          const double d2 = segment_segment_dist2(a0, a1, b0, b1);
          const std::pair<int, int> key{c.eoff[i] + static_cast<int>(ea), c.eoff[j] + static_cast<int>(eb)};
          if (d2 < cut2 * (1 + 1e-9)) may_e.insert(key);
          const Vec3 da = a1 - a0, db = b1 - b0, r = b0 - a0, cr = da.cross(db);
          const double cc = cr.squaredNorm();
          if (cc < 0.01 * da.squaredNorm() * db.squaredNorm()) continue;  // near-parallel
          const double sp = r.cross(db).dot(cr) / cc, tp = r.cross(da).dot(cr) / cc;
          if (sp > 0.01 && sp < 0.99 && tp > 0.01 && tp < 0.99 && d2 < cut2 * (1 - 1e-6))
            must_e.insert(key);
        }
    }

  std::map<std::pair<int, int>, std::pair<int, int>> got_v;
  for (const VertexContact& vc : w.vertex_contacts())
    got_v[{vc.vertex, vc.j}] = {vc.nface, vc.nedge + vc.nvert};
  std::set<std::pair<int, int>> got_e;
  for (const EdgeContact& ec : w.edge_contacts()) got_e.insert({ec.ea, ec.eb});

  EXPECT_GT(want_v.size(), 50u) << "the scene must be dense enough to test anything";
  EXPECT_GT(must_e.size(), 20u);
  EXPECT_EQ(got_v.size(), want_v.size());
  int missing_v = 0, wrong_counts = 0, extra_v = 0;
  for (const auto& [key, counts] : want_v) {
    auto it = got_v.find(key);
    if (it == got_v.end()) {
      ++missing_v;
    } else if (it->second != counts) {
      ++wrong_counts;
    }
  }
  for (const auto& [key, counts] : got_v) extra_v += want_v.count(key) ? 0 : 1;
  int missing_e = 0, extra_e = 0;
  for (const auto& key : must_e) missing_e += got_e.count(key) ? 0 : 1;
  for (const auto& key : got_e) extra_e += may_e.count(key) ? 0 : 1;
  std::printf("skin %.1e: %zu vertex contacts (brute force %zu), %zu edge contacts (%zu must, %zu may), "
              "%zu body pairs\n",
              skin, got_v.size(), want_v.size(), got_e.size(), must_e.size(), may_e.size(),
              w.body_pairs().size());
  EXPECT_EQ(missing_v, 0);
  EXPECT_EQ(wrong_counts, 0);
  EXPECT_EQ(extra_v, 0);
  EXPECT_EQ(missing_e, 0);
  EXPECT_EQ(extra_e, 0);
}

// A closed box: |x| <= hx, |y| <= hy, z in [z0, z1] (m); floor, top, then the sides.
void add_box_walls(World& w, double hx, double hy, double z0, double z1) {
  w.add_wall(phys::plane_wall("floor", Vec3(0, 0, z0), Vec3::UnitZ()));
  w.add_wall(phys::plane_wall("top", Vec3(0, 0, z1), -Vec3::UnitZ()));
  w.add_wall(phys::plane_wall("xmin", Vec3(-hx, 0, 0), Vec3::UnitX()));
  w.add_wall(phys::plane_wall("xmax", Vec3(hx, 0, 0), -Vec3::UnitX()));
  w.add_wall(phys::plane_wall("ymin", Vec3(0, -hy, 0), Vec3::UnitY()));
  w.add_wall(phys::plane_wall("ymax", Vec3(0, hy, 0), -Vec3::UnitY()));
}

// Steps w by blocks of 100 steps, the state hash after each block in *hash and
// the active contacts summed over every step in *contact_steps.
void step_blocks(World& w, int blocks, std::vector<std::uint64_t>* hash, std::int64_t* contact_steps) {
  for (int block = 0; block < blocks; ++block) {
    for (int k = 0; k < 100; ++k) {
      w.step();
      *contact_steps += w.stats().active_contacts;
    }
    hash->push_back(w.state_hash());
  }
}

std::unique_ptr<TestWorld> make_mixed_motion_scene(double relist_fraction, bool sleep) {
  WorldSettings s;  // paper defaults: k_n = k_t = k_I = k_II = 5.5e6, mu = 0.3
  s.gravity = Vec3(0, 0, -kG);
  s.normal_damping = 0.1;
  s.neighbor_skin = 2e-4;
  s.relist_fraction = relist_fraction;
  s.contact_sleep = sleep;
  s.parallel_min = 1;
  auto w = std::make_unique<TestWorld>(s);
  const int sphere = w->add_shape(make_sphere(0.004));
  const int box = w->add_shape(make_box(Vec3(0.010, 0.008, 0.006), 0.001));
  const int cube = w->add_shape(make_box(Vec3::Constant(0.01), 0.001));
  const int nx = 6, ny = 6, nz = 6;
  const double pitch = 0.0145;
  const Vec3 lo(-0.5 * (nx - 1) * pitch, -0.5 * (ny - 1) * pitch, 0.012);
  const Vec3 centre = lo + 0.5 * pitch * Vec3(nx - 1, ny - 1, nz - 1);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(-1, 1);
  int k_body = 0;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const Vec3 x = lo + pitch * Vec3(i, j, k);
        if (k == 0) {  // bonded cube pairs over two sites, spinning about z
          if (i % 2 == 1) continue;
          const Vec3 mid = x + Vec3(0.5 * pitch, 0, 0);
          const Vec3 om(0, 0, 300 + 300 * std::abs(u(rng)));
          const Vec3 arm(0.005, 0, 0);
          const int a = w->add_body(cube, 2000, mid - arm, Quat::Identity(), om.cross(-arm), om, false);
          const int b = w->add_body(cube, 2000, mid + arm, Quat::Identity(), om.cross(arm), om, false);
          w->add_interface(a, b, 0.5 + 2.5 * std::abs(u(rng)), 0.5 + 2.5 * std::abs(u(rng)));
          continue;
        }
        const Quat q = Quat(Eigen::AngleAxisd(3.0 * u(rng), Vec3(u(rng), u(rng), 1).normalized()));
        const Vec3 dir = Vec3(u(rng), u(rng), u(rng)).normalized();
        // Converging on the centre at up to ~2 m/s; one in eight flying at 3 m/s.
        const Vec3 v = k_body % 8 == 0 ? Vec3(3.0 * dir) : Vec3(-60.0 * (x - centre) + 0.05 * dir);
        w->add_body(k_body % 2 ? box : sphere, 2000, x, q, v,
                    50.0 * Vec3(u(rng), u(rng), u(rng)), false);
        ++k_body;
      }
  add_box_walls(*w, -lo.x() + 0.009, -lo.y() + 0.009, lo.z() - 0.008, lo.z() + (nz - 1) * pitch + 0.008);
  w->set_dt(0.5 * w->critical_time_step());
  return w;
}

TEST_F(Neighbor, PartialRebuildsAndContactSleepGiveTheSameBits) {
  struct Run {
    std::vector<std::uint64_t> hash;
    std::int64_t rebuilds = 0, relisted = 0, contact_steps = 0, listed = 0, evaluated = 0;
    size_t breaks = 0;
    int bodies = 0;
  };
  auto run = [](double relist_fraction, bool sleep) {
    auto w = make_mixed_motion_scene(relist_fraction, sleep);
    EXPECT_TRUE(w->initial_overlaps(0).empty());
    Run r;
    step_blocks(*w, 30, &r.hash, &r.contact_steps);
    r.rebuilds = w->stats().rebuilds;
    r.relisted = w->profile().relisted_bodies;
    r.listed = w->profile().contacts_listed;
    r.evaluated = w->profile().contacts_evaluated;
    r.breaks = w->breaks().size();
    r.bodies = w->body_count();
    std::printf("relist_fraction %5.2f, sleep %d: %lld rebuilds, %.1f of %d bodies listed anew per "
                "rebuild, %.3f of the listed contacts evaluated, %zu of %zu interfaces broken, "
                "%lld contact-steps, hash %016llx\n",
                relist_fraction, sleep ? 1 : 0, static_cast<long long>(r.rebuilds),
                static_cast<double>(r.relisted) / static_cast<double>(r.rebuilds), r.bodies,
                static_cast<double>(r.evaluated) / static_cast<double>(r.listed), r.breaks,
                w->interfaces().size(), static_cast<long long>(r.contact_steps),
                static_cast<unsigned long long>(r.hash.back()));
    return r;
  };
  const Run full = run(-1, false);  // full rebuilds, every listed contact evaluated
  EXPECT_EQ(full.relisted, full.rebuilds * full.bodies);
  EXPECT_GT(full.breaks, 3u) << "the scene must break interfaces during the run";
  EXPECT_GT(full.rebuilds, 30);
  EXPECT_GT(full.contact_steps, 3000) << "the bodies must collide";
  for (double f : {0.25, 0.45}) {
    const Run part = run(f, false);
    EXPECT_EQ(part.hash, full.hash) << "relist_fraction " << f;
    EXPECT_EQ(part.breaks, full.breaks);
    EXPECT_LT(part.relisted, part.rebuilds * part.bodies * 4 / 5) << "the rebuilds must be partial";
  }
  for (double f : {-1.0, 0.25}) {
    const Run slept = run(f, true);
    EXPECT_EQ(slept.hash, full.hash) << "contact sleep, relist_fraction " << f;
    EXPECT_EQ(slept.breaks, full.breaks);
    EXPECT_LT(slept.evaluated, full.evaluated * 2 / 3) << "contacts must sleep";
  }
}

// The adaptive step's contact bound rules most bodies out by cheaper bounds
// (timestep.cpp: tier 0, then block_bound with an upper bound on the 3 x 3
// block's eigenvalue) and solves only the rest exactly; the largest value must
// be the one an exact solve of every touched body gives, bit for bit, or the
// pruning skipped the fastest body. Checked every 25 steps of the mixed scene (5,000 steps)
// (collisions, breaks, walls), body by body and, with the bonded pairs made
// rigid groups, by owner.
TEST_F(Neighbor, AdaptiveBoundPruningKeepsTheExactLargest) {
  for (bool grouped : {false, true}) {
    auto w = make_mixed_motion_scene(0.25, false);
    if (grouped)
      for (const BondInterface& f : std::vector<BondInterface>(w->interfaces()))
        if (f.a % 3 == 0) w->add_rigid_group({f.a, f.b});
    int checked = 0, touching = 0;
    for (int block = 0; block < 200; ++block) {
      w->run(25);
      const double pruned = w->contact_omega2_of(true), exact = w->contact_omega2_of(true, false);
      EXPECT_EQ(pruned, exact) << "grouped " << grouped << ", step " << w->step_count();
      ++checked;
      touching += pruned > 0;
      // the scratch is left clean: the next pruned call agrees too
      EXPECT_EQ(w->contact_omega2_of(true), pruned);
    }
    EXPECT_EQ(checked, 200);
    EXPECT_GT(touching, 120) << "the bodies must touch for the check to mean anything";
  }
}

// Contact sleep against rotation: needles (4 x 0.3 x 0.3 cm boxes) spinning at
// 800 to 1200 rad/s about tilted axes, each with a sphere 0.55 to 0.85 rad ahead
// of either tip in its sweep, no gravity, in a closed box. A needle's centre
// hardly moves, so the contacts its tips make come from rotation alone (2 cm
// arm, ~20 m/s): a listed contact put to sleep while a tip was apart is reached
// again by the sweep, and the collisions reverse spins and velocities. The wake
// must count each body's rotation chord (World::step_motion: 2 bound |dq.vec|),
// not only its centre's travel: with the chord dropped, the sleeping run misses
// tip contacts and its hashes part from the awake run's (test 5 above).
std::unique_ptr<TestWorld> make_spinning_needle_scene(bool sleep) {
  WorldSettings s;  // paper defaults: k_n = k_t = 5.5e6, mu = 0.3
  s.gravity = Vec3::Zero();
  s.normal_damping = 0.05;
  s.neighbor_skin = 2e-4;
  s.relist_fraction = 0.25;
  s.contact_sleep = sleep;
  s.parallel_min = 1;
  auto w = std::make_unique<TestWorld>(s);
  const int needle = w->add_shape(make_box(Vec3(0.040, 0.003, 0.003), 0.0005));
  const int sphere = w->add_shape(make_sphere(0.003));
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 4;
  const double pitch = 0.045;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const Vec3 x(pitch * (i - 0.5 * (n - 1)), pitch * (j - 0.5 * (n - 1)), 0);
      // Spin axis a (tilted from z); the needle lies across it, at a random angle.
      const Vec3 a = Vec3(0.05 + 0.25 * u(rng), 0.3 * u(rng), 1).normalized();
      const double spin = (1000 + 200 * u(rng)) * ((i + j) % 2 ? 1 : -1);
      const Quat q = Quat(Eigen::AngleAxisd(3.0 * u(rng), a)) *
                     Quat(Eigen::AngleAxisd(std::acos(a.z()), Vec3::UnitZ().cross(a).normalized()));
      w->add_body(needle, kRho, x, q, 0.02 * Vec3(u(rng), u(rng), u(rng)), spin * a, false);
      // A sphere ahead of each tip in the sweep (0.5 to 1.2 rad ahead, 1.2 to
      // 1.6 cm out), drifting slowly: struck within the first quarter turn.
      for (int k = 0; k < 2; ++k) {
        const double phi = std::copysign(0.7 + 0.15 * u(rng), spin);
        const double rho = 0.012 + 0.004 * std::abs(u(rng));
        const Vec3 tip = (k ? -1.0 : 1.0) * (q * Vec3::UnitX());
        const Vec3 dir = Quat(Eigen::AngleAxisd(phi, a)) * tip;
        w->add_body(sphere, kRho, x + rho * dir + 0.001 * u(rng) * a, Quat::Identity(),
                    0.3 * Vec3(u(rng), u(rng), u(rng)), Vec3::Zero(), false);
      }
    }
  add_box_walls(*w, 0.5 * n * pitch + 0.002, 0.5 * n * pitch + 0.002, -0.014, 0.014);
  w->set_dt(0.5 * w->critical_time_step());
  return w;
}

TEST_F(Neighbor, ContactSleepCountsTheSweepOfSpinningBodies) {
  struct Run {
    std::vector<std::uint64_t> hash;
    std::int64_t contact_steps = 0, listed = 0, evaluated = 0;
  };
  auto run = [](bool sleep) {
    auto w = make_spinning_needle_scene(sleep);
    EXPECT_TRUE(w->initial_overlaps(0).empty());
    Run r;
    step_blocks(*w, 40, &r.hash, &r.contact_steps);
    r.listed = w->profile().contacts_listed;
    r.evaluated = w->profile().contacts_evaluated;
    std::printf("sleep %d: dt %.3g s, %lld rebuilds, %.3f of the listed contacts evaluated, %lld contact-steps, hash %016llx\n",
                sleep ? 1 : 0, w->params().dt, static_cast<long long>(w->stats().rebuilds), static_cast<double>(r.evaluated) / static_cast<double>(r.listed),
                static_cast<long long>(r.contact_steps), static_cast<unsigned long long>(r.hash.back()));
    return r;
  };
  const Run awake = run(false);
  EXPECT_GT(awake.contact_steps, 2000) << "the needles must strike the spheres and each other";
  const Run slept = run(true);
  EXPECT_EQ(slept.hash, awake.hash);
  EXPECT_EQ(slept.contact_steps, awake.contact_steps);
  // Few listed contacts here are apart without a face separating their pair
  // (those are skipped awake too), so sleep saves little; it must happen.
  EXPECT_LT(slept.evaluated, awake.evaluated) << "contacts must sleep";
}

TEST_F(Neighbor, ListHoldsEveryFeaturePairWithinReach) {
  check_list_against_brute_force(2e-3, 11);  // skin 4 r: far-reaching lists
  check_list_against_brute_force(1e-4, 12);  // the oedometer's skin (0.2 r)
}

}  // namespace
}  // namespace tube
