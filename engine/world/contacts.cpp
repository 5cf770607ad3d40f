// Contact forces of the World: the force loop over the listed body pairs
// (vertex and edge contacts through the kernels of collision/, contact sleep,
// separating faces), the wall contacts, and the per-body sums with gravity and
// damping. The neighbour list they run over is built in world/neighbor_list.cpp.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "collision/distance.hpp"
#include "law/contact_law.hpp"
#include "world/world.hpp"

namespace tube {

CoreFeatures World::core_features() const {
  CoreFeatures c;
  c.vertex = scratch_.wv.data();
  c.edge = scratch_.ew.data();
  c.edge_len2 = model_.ewl2.data();
  c.edge_vertex = model_.edge.data();
  c.face = scratch_.fw.data();
  c.face_start = model_.fstart.data();
  c.face_count = model_.fcount.data();
  c.face_vertex = model_.fidx.data();
  c.vertex_nbr_start = model_.vnbr_start.data();
  c.vertex_nbr = model_.vnbr.data();
  return c;
}

bool World::core_point(const VertexContact& c, const CoreFeatures& core, CorePoint* out) const {
  std::uint16_t hint = c.last_face;
  return vertex_core_point(scratch_.wv[c.vertex], model_.radius[c.i] + model_.radius[c.j],
                           &cache_.cand[c.cand], c.nface, c.nedge, c.nvert, core, &hint, out,
                           nullptr);
}

bool World::evaluate_vertex(const VertexContact& c, const CoreFeatures& core, std::uint16_t* hint,
                            CorePoint* out, double* gap) const {
  if (gap) *gap = 0;
  const double rsum = model_.radius[c.i] + model_.radius[c.j];
  if (!vertex_core_point(scratch_.wv[c.vertex], rsum, &cache_.cand[c.cand], c.nface, c.nedge,
                         c.nvert, core, hint, out, gap))
    return false;
  // A vertex-vertex pair is counted from the body of lower index, when mutual.
  if (out->kind != FeatureKind::vertex || (c.i < c.j && vertex_pair_mutual(c.vertex, out->feature, core)))
    return true;
  if (gap) *gap = std::sqrt(out->dist2) - rsum;  // < 0 when touching
  return false;
}

bool World::edge_closest(const EdgeContact& c, Vec3* pa, Vec3* pb, double* dist2,
                         double* gap) const {
  if (!edge_edge_contact(scratch_.ew[c.ea], model_.ewl2[c.ea], scratch_.ew[c.eb], model_.ewl2[c.eb],
                         model_.radius[c.i] + model_.radius[c.j], pa, pb, dist2, gap))
    return false;
  // Normal cones: w must point out of body i through edge ea, and -w out of
  // body j through eb.
  const Vec3 w = *pb - *pa;
  auto cone = [&](int e, const Vec3& dir) {
    const std::array<int, 2>& f = model_.eface[e];
    return f[0] >= 0 && f[1] >= 0 &&
           edge_in_cone(scratch_.fw[f[0]].n, scratch_.fw[f[1]].n, scratch_.ew[e].d, model_.ewl2[e],
                        dir, *dist2);
  };
  return cone(c.ea, w) && cone(c.eb, -w);
}

template <class C>
Vec3 World::contact_force(C& c, const Vec3& pa, const Vec3& pb, double dist2, double spring_dt,
                          Vec3* ta, Vec3* tb, std::int64_t* excessive) const {
  const int i = c.i, j = c.j;
  const double ri = model_.radius[i], rj = model_.radius[j], rsum = ri + rj;
  if (!(dist2 < rsum * rsum)) {
    c.active = 0;
    c.ft.setZero();
    return Vec3::Zero();
  }
  if (!(dist2 > 0)) {  // coincident cores: no normal; the overlap monitor reports it
    ++*excessive;
    c.active = 0;
    return Vec3::Zero();
  }
  const double d = std::sqrt(dist2);
  const Vec3 nrm = (pb - pa) / d;
  const double overlap = rsum - d;
  // Contact point: middle of the overlap of the two spheres along the normal.
  const Vec3 pc = pa + (ri - 0.5 * overlap) * nrm;
  const Vec3 ai = pc - state_.x[i], aj = pc - state_.x[j];
  const Vec3 vrel =
      (state_.v[j] + state_.omega[j].cross(aj)) - (state_.v[i] + state_.omega[i].cross(ai));
  const ContactLawParams law{settings_.kn, settings_.kt, params_.friction,
                             2 * settings_.normal_damping};
  double cn = 0;
  if (law.two_zeta > 0) {
    const double imass = model_.inv_mass[i] + model_.inv_mass[j];
    cn = normal_dashpot(law, imass > 0 ? 1.0 / imass : std::min(model_.mass[i], model_.mass[j]));
  }
  const Vec3 f = frictional_contact_force(nrm, overlap, vrel, cn, spring_dt, law, c.ft);
  c.active = 1;
  if (overlap > settings_.max_overlap_fraction * std::min(ri, rj)) ++*excessive;
  // Torques about each centre: body j takes f at pc, body i takes -f.
  *ta += ai.cross(-f);
  *tb += aj.cross(f);
  return f;
}

bool World::separates(int g, int body, double rsum) const {
  const Vec3& n = scratch_.fw[g].n;
  const double d = scratch_.fw[g].d + rsum;
  const int v0 = model_.voff[body],
            v1 = v0 + static_cast<int>(model_.shapes[model_.shape[body]].vertices.size());
  for (int v = v0; v < v1; ++v)
    if (n.dot(scratch_.wv[v]) < d) return false;
  return true;
}

int World::find_separating_face(int a, int b, double rsum) const {
  for (int side = 0; side < 2; ++side) {
    const int self = side == 0 ? a : b, other = side == 0 ? b : a;
    const int f0 = model_.foff[self],
              f1 = f0 + static_cast<int>(model_.shapes[model_.shape[self]].faces.size());
    for (int g = f0; g < f1; ++g)
      if (separates(g, other, rsum)) return g;
  }
  return -1;
}

void World::compute_contact_forces(double spring_dt) {
  const int np = static_cast<int>(cache_.pairs.size());
  const CoreFeatures core = core_features();
  if (!sleep_consistent()) reset_sleep();
  const bool sleep = settings_.contact_sleep;
  std::int64_t active = 0, excessive = 0, evaluated = 0;
  int first_bad = std::numeric_limits<int>::max();
  const auto threads = static_cast<size_t>(omp_get_max_threads());
  if (scratch_.edge_geom.size() < threads) scratch_.edge_geom.resize(threads);
  // One task per body pair; each pair's contacts are summed in list order into
  // the pair's slot (no shared writes), so which thread evaluates a pair changes
  // no result. Each thread takes one contiguous range of pairs: the pairs are in
  // order of their first body, so a thread takes mostly the pairs of the bodies
  // whose features it wrote in the drift and reads them from its own cache (a
  // dynamic schedule sent half the feature reads to the other core: on 2
  // threads, contact_bench 443 -> 553 steps/s). The ranges hold equal work, not
  // equal counts (balanced_split): the work of a pair is 1 + the contacts it
  // evaluated at the last step, and on the dense sample-6 state equal counts
  // left one thread waiting 96 of 231 us per step.
  const int nthreads = np >= settings_.parallel_min ? static_cast<int>(threads) : 1;
  std::vector<std::int32_t>& cost = scratch_.pair_cost;
  if (cost.size() != static_cast<size_t>(np) || scratch_.pair_cost_list != stats_.rebuilds) {
    cost.resize(np);  // a new list: its listed contacts until evaluated
    for (int p = 0; p < np; ++p)
      cost[p] = 1 + (cache_.pairs[p].v1 - cache_.pairs[p].v0) + (cache_.pairs[p].e1 - cache_.pairs[p].e0);
    scratch_.pair_cost_list = stats_.rebuilds;
  }
  // Each thread's share of the work in proportion to the rate it kept up over
  // the last steps (RateSplit). Equal work did not balance: on the dense
  // sample-6 state the first thread's pairs took 1.7 times as long per evaluated
  // contact (241 against 137 us per step); by rate the stage took 248 -> 179 us
  // per step on 2 threads.
  RateSplit& split = scratch_.pair_split;
  split.split(cost, nthreads);
#pragma omp parallel num_threads(nthreads) reduction(+ : active, excessive, evaluated) reduction(min : first_bad) if (nthreads > 1)
  {
  const int thread = omp_get_thread_num();
  const double start = nthreads > 1 ? omp_get_wtime() : 0.0;
  for (int p = split.bounds[thread]; p < split.bounds[thread + 1]; ++p) {
    // The pair's work, for the next step's split: set on every way out of the body.
    struct CostOnExit {
      std::int32_t& cost;
      const std::int64_t& evaluated;
      const std::int64_t before;
      ~CostOnExit() { cost = static_cast<std::int32_t>(1 + (evaluated - before)); }
    } cost_on_exit{cost[p], evaluated, evaluated};
    using EdgeGeom = StepScratch::EdgeGeom;
    std::vector<EdgeGeom>& egeom = scratch_.edge_geom[omp_get_thread_num()].v;
    BodyPair& bp = cache_.pairs[p];
    Vec3 fb = Vec3::Zero(), ta = Vec3::Zero(), tb = Vec3::Zero();
    std::int64_t bad = 0;
    const double rsum = model_.radius[bp.a] + model_.radius[bp.b];
    // Contact sleep (World::cache_.path): a contact whose wake the pair's path sum
    // has not reached is apart, inactive and without spring (it was so when
    // its wake was set), and evaluating it would find it so again: it is
    // skipped, and a pair whose contacts all sleep is skipped whole. A wake is
    // set a slack of 1e-9 rsum (~1e-12 m, far above the round-off of the
    // positions) short of its bound.
    const double pab = cache_.path[bp.a] + cache_.path[bp.b];
    if (sleep && cache_.pwake[p] > pab) {
      cache_.pf[p].setZero();
      cache_.pta[p].setZero();
      cache_.ptb[p].setZero();
      continue;
    }
    const double slack = 1e-9 * rsum;
    double pmin = std::numeric_limits<double>::infinity();
    if (bp.sep_face >= 0 &&
        separates(bp.sep_face,
                  model_.vbody[model_.fidx[model_.fstart[bp.sep_face]]] == bp.a ? bp.b : bp.a,
                  rsum)) {
      if (bp.live) {  // separated since the last step: release every spring
        for (int k = bp.v0; k < bp.v1; ++k) {
          cache_.vcon[k].active = 0;
          cache_.vcon[k].ft.setZero();
        }
        for (int k = bp.e0; k < bp.e1; ++k) {
          cache_.econ[k].active = 0;
          cache_.econ[k].ft.setZero();
        }
        bp.live = 0;
      }
      cache_.pf[p].setZero();
      cache_.pta[p].setZero();
      cache_.ptb[p].setZero();
      continue;
    }
    std::int64_t pair_active = 0;
    // Edge contacts first: their geometry decides which vertex-edge contacts
    // they take over (below).
    const int ne = bp.e1 - bp.e0;
    egeom.resize(ne);
    for (int m = 0; m < ne; ++m) {
      EdgeGeom& g = egeom[m];
      double& wake = cache_.ewake[bp.e0 + m];
      if (sleep && wake > pab) {  // asleep: not touching
        g.valid = false;
        pmin = std::min(pmin, wake);
        continue;
      }
      double gap = 0;
      ++evaluated;
      g.valid =
          edge_closest(cache_.econ[bp.e0 + m], &g.pa, &g.pb, &g.d2, &gap) && g.d2 < rsum * rsum;
      wake = g.valid ? 0.0 : pab + gap - slack;
      pmin = std::min(pmin, wake);
    }
    for (int k = bp.v0; k < bp.v1; ++k) {
      VertexContact& c = cache_.vcon[k];
      double& wake = cache_.vwake[k];
      if (sleep && wake > pab) {  // asleep: apart, inactive, no spring
        pmin = std::min(pmin, wake);
        continue;
      }
      ++evaluated;
      CorePoint cp;
      double gap = 0;
      const bool near = evaluate_vertex(c, core, &c.last_face, &cp, &gap);
      const Vec3& pb = cp.p;
      const double d2 = cp.dist2;
      const FeatureKind kind = cp.kind;
      const int feature = cp.feature;
      if (!near || !(d2 < rsum * rsum)) {
        if (near) gap = std::sqrt(d2) - rsum;  // apart
        wake = pab + gap - slack;
        pmin = std::min(pmin, wake);
        c.active = 0;
        c.ft.setZero();
        continue;
      }
      wake = 0;
      pmin = 0;
      if (kind == FeatureKind::edge) {
        // An edge ending at this vertex whose edge contact with the same edge of
        // j holds carries this overlap: its closest points are closer. The
        // tangential spring moves over to it when it takes over.
        bool taken = false;
        for (int m = 0; m < ne && !taken; ++m) {
          if (!egeom[m].valid) continue;
          EdgeContact& e = cache_.econ[bp.e0 + m];
          const int mine = c.i == e.i ? e.ea : e.eb, theirs = c.i == e.i ? e.eb : e.ea;
          if (theirs != feature ||
              (model_.edge[mine][0] != c.vertex && model_.edge[mine][1] != c.vertex))
            continue;
          // Only when the crossing is on this vertex's half of its edge: for two
          // nearly parallel edges along each other, the vertex contact at the far
          // end stays, so the line contact keeps two points as its edges turn
          // from parallel (two vertex contacts) to crossing.
          const Vec3& m0 = scratch_.wv[model_.edge[mine][0]];
          const Vec3 dm = scratch_.wv[model_.edge[mine][1]] - m0;
          const double s_half = ((c.i == e.i ? egeom[m].pa : egeom[m].pb) - m0).dot(dm) / dm.squaredNorm();
          if ((model_.edge[mine][0] == c.vertex) != (s_half < 0.5)) continue;
          taken = true;
          if (c.active && !e.active) e.ft = c.i == e.i ? c.ft : Vec3(-c.ft);
        }
        if (taken) {
          c.active = 0;
          c.ft.setZero();
          continue;
        }
      }
      c.kind = kind;
      // Forces are on j = the other body; orient them onto the pair's (a, b).
      Vec3 ti = Vec3::Zero(), tj = Vec3::Zero();
      const Vec3 f = contact_force(c, scratch_.wv[c.vertex], pb, d2, spring_dt, &ti, &tj, &bad);
      if (c.i == bp.a) {
        fb += f;
        ta += ti;
        tb += tj;
      } else {
        fb -= f;
        ta += tj;
        tb += ti;
      }
      pair_active += c.active;
    }
    for (int m = 0; m < ne; ++m) {
      EdgeContact& c = cache_.econ[bp.e0 + m];
      const EdgeGeom& g = egeom[m];
      if (!g.valid) {
        c.active = 0;
        c.ft.setZero();
        continue;
      }
      fb += contact_force(c, g.pa, g.pb, g.d2, spring_dt, &ta, &tb, &bad);
      pair_active += c.active;
    }
    active += pair_active;
    cache_.pwake[p] = pair_active > 0 ? 0.0 : pmin;
    bp.live = pair_active > 0;
    bp.sep_face = bp.live ? -1 : find_separating_face(bp.a, bp.b, rsum);
    cache_.pf[p] = fb;
    cache_.pta[p] = ta;
    cache_.ptb[p] = tb;
    if (bad > 0) {
      excessive += bad;
      first_bad = std::min(first_bad, p);
    }
  }
  if (nthreads > 1) split.record(thread, omp_get_wtime() - start);
  }
  stats_.active_contacts = active;
  profile_.contacts_listed += static_cast<std::int64_t>(cache_.vcon.size() + cache_.econ.size());
  profile_.contacts_evaluated += evaluated;
  if (excessive > 0) {
    std::ostringstream os;
    const BodyPair& bp = cache_.pairs[first_bad];
    os << "overlap deeper than " << settings_.max_overlap_fraction
       << " x the rounding radius between bodies " << bp.a << " and " << bp.b;
    if (diag_.first_step < 0) {
      // The deepest sub-element contact of that pair, for the message.
      const double rsum = model_.radius[bp.a] + model_.radius[bp.b];
      double deepest = -1;
      std::string what;
      static const char* kKind[] = {"vertex-vertex", "vertex-edge", "vertex-face"};
      for (int k = bp.v0; k < bp.v1; ++k) {
        CorePoint cp;
        std::uint16_t hint = cache_.vcon[k].last_face;
        if (!evaluate_vertex(cache_.vcon[k], core, &hint, &cp)) continue;
        const double ov = rsum - std::sqrt(cp.dist2);
        if (ov > deepest) {
          deepest = ov;
          what = std::string(kKind[static_cast<int>(cp.kind)]) + " contact of vertex " +
                 std::to_string(cache_.vcon[k].vertex - model_.voff[cache_.vcon[k].i]) +
                 " of body " + std::to_string(cache_.vcon[k].i);
        }
      }
      for (int k = bp.e0; k < bp.e1; ++k) {
        Vec3 pa, pb;
        double d2;
        if (!edge_closest(cache_.econ[k], &pa, &pb, &d2)) continue;
        const double ov = rsum - std::sqrt(d2);
        if (ov > deepest) {
          deepest = ov;
          what = "edge-edge contact";
        }
      }
      if (deepest > 0)
        os << ": " << deepest << " m, " << what << " (r = " << model_.radius[bp.a] << " m)";
    }
    note_problem(&diag_.excessive_overlaps, excessive, os.str());
  }
}

ContactCounts World::contact_counts() const {
  ContactCounts n;
  n.listed_vertex = static_cast<std::int64_t>(cache_.vcon.size());
  n.listed_edge = static_cast<std::int64_t>(cache_.econ.size());
  n.listed_wall = static_cast<std::int64_t>(cache_.wall_contacts.size());
  for (const VertexContact& c : cache_.vcon) {
    if (!c.active) continue;
    if (c.kind == FeatureKind::vertex) ++n.active_vv;
    else if (c.kind == FeatureKind::edge) ++n.active_ve;
    else ++n.active_vf;
  }
  for (const EdgeContact& c : cache_.econ) n.active_ee += c.active;
  for (const WallContact& c : cache_.wall_contacts) n.active_wall += c.active;
  return n;
}

double World::wall_overlap(const WallContact& c, Vec3* normal) const {
  const Wall& w = walls_[c.wall];
  const double r = model_.radius[c.body];
  const Vec3& p = scratch_.wv[c.vertex];
  if (w.kind == Wall::Kind::plane) {
    *normal = -w.normal;
    return r - w.normal.dot(p - w.point);
  }
  const Vec3 d = p - w.point;
  const Vec3 radial = d - d.dot(w.axis) * w.axis;
  const double rho = radial.norm();
  *normal = rho > 0 ? Vec3(radial / rho) : Vec3(w.axis.unitOrthogonal());
  return rho + r - w.radius;
}

std::vector<World::Overlap> World::initial_overlaps(double rel_tol) {
  update_features();
  rebuild_neighbor_list();
  std::vector<Overlap> out;
  auto check = [&](int i, int j, double dist2) {
    const double ov = model_.radius[i] + model_.radius[j] - std::sqrt(dist2);
    if (ov > rel_tol * std::min(model_.radius[i], model_.radius[j]))
      out.push_back({std::min(i, j), std::max(i, j), ov});
  };
  const CoreFeatures core = core_features();
  for (const VertexContact& c : cache_.vcon) {
    // As in the force loop, a pair of vertex spheres counts once.
    std::uint16_t hint = c.last_face;
    if (CorePoint cp; evaluate_vertex(c, core, &hint, &cp)) check(c.i, c.j, cp.dist2);
  }
  for (const EdgeContact& c : cache_.econ) {
    Vec3 pa, pb;
    double d2;
    if (edge_closest(c, &pa, &pb, &d2)) check(c.i, c.j, d2);
  }
  for (const WallContact& c : cache_.wall_contacts) {
    Vec3 nrm;
    const double ov = wall_overlap(c, &nrm);
    if (ov > rel_tol * model_.radius[c.body]) out.push_back({c.body, -1 - c.wall, ov});
  }
  return out;
}

void World::compute_wall_forces(double spring_dt) {
  const int nc = static_cast<int>(cache_.wall_contacts.size());
  const double dt = spring_dt;
  const ContactLawParams law{settings_.kn, settings_.kt, params_.wall_friction,
                             2 * settings_.normal_damping};
  const double frac = settings_.max_overlap_fraction;
  std::int64_t active = 0, excessive = 0;
  int first_bad = std::numeric_limits<int>::max();
#pragma omp parallel for schedule(static) reduction(+ : active, excessive) reduction(min : first_bad) if (nc >= settings_.parallel_min)
  for (int k = 0; k < nc; ++k) {
    WallContact& c = cache_.wall_contacts[k];
    const Wall& w = walls_[c.wall];
    const int b = c.body;
    const double r = model_.radius[b];
    const Vec3& p = scratch_.wv[c.vertex];
    Vec3 nrm;
    const double gap = -wall_overlap(c, &nrm);
    if (!(gap < 0)) {
      c.active = 0;
      c.ft.setZero();
      cache_.wf[k].setZero();
      cache_.wt[k].setZero();
      continue;
    }
    const double overlap = -gap;
    const Vec3 pc = p + (r - 0.5 * overlap) * nrm;
    const Vec3 a = pc - state_.x[b];
    // Wall velocity relative to the body point, i.e. the wall plays body j.
    const Vec3 vrel = w.velocity - (state_.v[b] + state_.omega[b].cross(a));
    // The law returns the force on the wall; the body takes its opposite. The
    // history ft is stored as the force on the body, hence the sign flips.
    Vec3 ft_wall = -c.ft;
    const Vec3 f_wall = frictional_contact_force(
        nrm, overlap, vrel, normal_dashpot(law, model_.mass[b]), dt, law, ft_wall);
    c.ft = -ft_wall;
    c.active = 1;
    ++active;
    cache_.wf[k] = -f_wall;
    cache_.wt[k] = a.cross(-f_wall);
    if (overlap > frac * r) {
      ++excessive;
      first_bad = std::min(first_bad, k);
    }
  }
  stats_.active_contacts += active;
  if (excessive > 0) {
    std::ostringstream os;
    os << "overlap deeper than " << frac << " x the rounding radius between body "
       << cache_.wall_contacts[first_bad].body << " and wall '"
       << walls_[cache_.wall_contacts[first_bad].wall].name << "'";
    note_problem(&diag_.excessive_overlaps, excessive, os.str());
  }
}

void World::sum_body_forces() {
  const int n = body_count();
  const double alpha = settings_.numerical_damping;
  const Vec3 g = settings_.gravity;
#pragma omp parallel for schedule(static) if (n >= settings_.parallel_min)
  for (int b = 0; b < n; ++b) {
    Vec3 f = Vec3::Zero(), t = Vec3::Zero();
    for (int e = cache_.body_pstart[b]; e < cache_.body_pstart[b + 1]; ++e) {
      const int entry = cache_.body_pentries[e];
      const int k = entry >> 1;
      if (entry & 1) {
        f += cache_.pf[k];
        t += cache_.ptb[k];
      } else {
        f -= cache_.pf[k];
        t += cache_.pta[k];
      }
    }
    for (int k = cache_.body_wstart[b]; k < cache_.body_wstart[b + 1]; ++k) {
      f += cache_.wf[k];
      t += cache_.wt[k];
    }
    for (int e = bond_set_.body_bstart[b]; e < bond_set_.body_bstart[b + 1]; ++e) {
      const int entry = bond_set_.body_bentries[e];
      const int k = entry >> 1;
      if (entry & 1) {
        f += bond_set_.bf[k];
        t += bond_set_.btb[k];
      } else {
        f -= bond_set_.bf[k];
        t += bond_set_.bta[k];
      }
    }
    scratch_.fc[b] = f;
    scratch_.tc[b] = t;
    if (model_.driven[b]) {
      scratch_.force[b] = f;
      scratch_.torque[b] = t;
      continue;
    }
    f += model_.mass[b] * g;
    if (alpha > 0) {
      // Cundall's numerical damping: each resultant component is reduced by
      // alpha |F_k| against the velocity component (Cundall & Strack 1979).
      for (int k = 0; k < 3; ++k) {
        f[k] -=
            alpha * std::abs(f[k]) * (state_.v[b][k] > 0 ? 1.0 : (state_.v[b][k] < 0 ? -1.0 : 0.0));
        t[k] -= alpha * std::abs(t[k]) *
                (state_.omega[b][k] > 0 ? 1.0 : (state_.omega[b][k] < 0 ? -1.0 : 0.0));
      }
    }
    scratch_.force[b] = f;
    scratch_.torque[b] = t;
  }
  // Reactions on the walls, summed in contact order.
  for (Wall& w : walls_) w.force.setZero();
  for (size_t k = 0; k < cache_.wall_contacts.size(); ++k)
    walls_[cache_.wall_contacts[k].wall].force -= cache_.wf[k];
}

}  // namespace tube
