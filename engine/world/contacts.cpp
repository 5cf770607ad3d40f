// Contact forces of the World: the force loop over the listed body pairs
// (vertex and edge contacts through the kernels of collision/, contact sleep,
// separating faces), the wall contacts, and the per-body sums with gravity and
// damping. The neighbour list they run over is built in world/neighbor_list.cpp.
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
  c.vertex = wv_.data();
  c.edge = ew_.data();
  c.edge_len2 = ewl2_.data();
  c.edge_vertex = edge_.data();
  c.face = fw_.data();
  c.face_start = fstart_.data();
  c.face_count = fcount_.data();
  c.face_vertex = fidx_.data();
  c.vertex_nbr_start = vnbr_start_.data();
  c.vertex_nbr = vnbr_.data();
  return c;
}

bool World::core_point(const VertexContact& c, const CoreFeatures& core, CorePoint* out) const {
  std::uint16_t hint = c.last_face;
  return vertex_core_point(wv_[c.vertex], radius_[c.i] + radius_[c.j], &cand_[c.cand], c.nface, c.nedge,
                           c.nvert, core, &hint, out, nullptr);
}

bool World::evaluate_vertex(const VertexContact& c, const CoreFeatures& core, std::uint16_t* hint,
                            CorePoint* out, double* gap) const {
  if (gap) *gap = 0;
  const double rsum = radius_[c.i] + radius_[c.j];
  if (!vertex_core_point(wv_[c.vertex], rsum, &cand_[c.cand], c.nface, c.nedge, c.nvert, core, hint,
                         out, gap))
    return false;
  // A vertex-vertex pair is counted from the body of lower index, when mutual.
  if (out->kind != FeatureKind::vertex || (c.i < c.j && vertex_pair_mutual(c.vertex, out->feature, core)))
    return true;
  if (gap) *gap = std::sqrt(out->dist2) - rsum;  // < 0 when touching
  return false;
}

bool World::edge_closest(const EdgeContact& c, Vec3* pa, Vec3* pb, double* dist2,
                         double* gap) const {
  if (!edge_edge_contact(ew_[c.ea], ewl2_[c.ea], ew_[c.eb], ewl2_[c.eb], radius_[c.i] + radius_[c.j],
                         pa, pb, dist2, gap))
    return false;
  // Normal cones: w must point out of body i through edge ea, and -w out of
  // body j through eb.
  const Vec3 w = *pb - *pa;
  auto cone = [&](int e, const Vec3& dir) {
    const std::array<int, 2>& f = eface_[e];
    return f[0] >= 0 && f[1] >= 0 && edge_in_cone(fw_[f[0]].n, fw_[f[1]].n, ew_[e].d, ewl2_[e], dir, *dist2);
  };
  return cone(c.ea, w) && cone(c.eb, -w);
}

template <class C>
Vec3 World::contact_force(C& c, const Vec3& pa, const Vec3& pb, double dist2, Vec3* ta, Vec3* tb,
                          std::int64_t* excessive) const {
  const int i = c.i, j = c.j;
  const double ri = radius_[i], rj = radius_[j], rsum = ri + rj;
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
  const Vec3 ai = pc - x_[i], aj = pc - x_[j];
  const Vec3 vrel = (v_[j] + omega_[j].cross(aj)) - (v_[i] + omega_[i].cross(ai));
  const ContactLawParams law{settings_.kn, settings_.kt, settings_.friction,
                             2 * settings_.normal_damping};
  double cn = 0;
  if (law.two_zeta > 0) {
    const double imass = inv_mass_[i] + inv_mass_[j];
    cn = normal_dashpot(law, imass > 0 ? 1.0 / imass : std::min(mass_[i], mass_[j]));
  }
  const Vec3 f = frictional_contact_force(nrm, overlap, vrel, cn, spring_dt_, law, c.ft);
  c.active = 1;
  if (overlap > settings_.max_overlap_fraction * std::min(ri, rj)) ++*excessive;
  // Torques about each centre: body j takes f at pc, body i takes -f.
  *ta += ai.cross(-f);
  *tb += aj.cross(f);
  return f;
}

bool World::separates(int g, int body, double rsum) const {
  const Vec3& n = fw_[g].n;
  const double d = fw_[g].d + rsum;
  const int v0 = voff_[body], v1 = v0 + static_cast<int>(shapes_[shape_[body]].vertices.size());
  for (int v = v0; v < v1; ++v)
    if (n.dot(wv_[v]) < d) return false;
  return true;
}

int World::find_separating_face(int a, int b, double rsum) const {
  for (int side = 0; side < 2; ++side) {
    const int self = side == 0 ? a : b, other = side == 0 ? b : a;
    const int f0 = foff_[self], f1 = f0 + static_cast<int>(shapes_[shape_[self]].faces.size());
    for (int g = f0; g < f1; ++g)
      if (separates(g, other, rsum)) return g;
  }
  return -1;
}

void World::compute_contact_forces() {
  const int np = static_cast<int>(pairs_.size());
  const CoreFeatures core = core_features();
  if (!sleep_consistent()) reset_sleep();
  const bool sleep = settings_.contact_sleep;
  std::int64_t active = 0, excessive = 0, evaluated = 0;
  int first_bad = std::numeric_limits<int>::max();
  // One task per body pair; each pair's contacts are summed in list order into
  // the pair's slot (no shared writes).
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : active, excessive, evaluated) reduction(min : first_bad) if (np >= settings_.parallel_min)
  for (int p = 0; p < np; ++p) {
    struct EdgeGeom {
      bool valid;
      Vec3 pa, pb;
      double d2;
    };
    static thread_local std::vector<EdgeGeom> egeom;
    BodyPair& bp = pairs_[p];
    Vec3 fb = Vec3::Zero(), ta = Vec3::Zero(), tb = Vec3::Zero();
    std::int64_t bad = 0;
    const double rsum = radius_[bp.a] + radius_[bp.b];
    // Contact sleep (World::path_): a contact whose wake the pair's path sum
    // has not reached is apart, inactive and without spring (it was so when
    // its wake was set), and evaluating it would find it so again: it is
    // skipped, and a pair whose contacts all sleep is skipped whole. A wake is
    // set a slack of 1e-9 rsum (~1e-12 m, far above the round-off of the
    // positions) short of its bound.
    const double pab = path_[bp.a] + path_[bp.b];
    if (sleep && pwake_[p] > pab) {
      pf_[p].setZero();
      pta_[p].setZero();
      ptb_[p].setZero();
      continue;
    }
    const double slack = 1e-9 * rsum;
    double pmin = std::numeric_limits<double>::infinity();
    if (bp.sep_face >= 0 &&
        separates(bp.sep_face, vbody_[fidx_[fstart_[bp.sep_face]]] == bp.a ? bp.b : bp.a, rsum)) {
      if (bp.live) {  // separated since the last step: release every spring
        for (int k = bp.v0; k < bp.v1; ++k) {
          vcon_[k].active = 0;
          vcon_[k].ft.setZero();
        }
        for (int k = bp.e0; k < bp.e1; ++k) {
          econ_[k].active = 0;
          econ_[k].ft.setZero();
        }
        bp.live = 0;
      }
      pf_[p].setZero();
      pta_[p].setZero();
      ptb_[p].setZero();
      continue;
    }
    std::int64_t pair_active = 0;
    // Edge contacts first: their geometry decides which vertex-edge contacts
    // they take over (below).
    const int ne = bp.e1 - bp.e0;
    egeom.resize(ne);
    for (int m = 0; m < ne; ++m) {
      EdgeGeom& g = egeom[m];
      double& wake = ewake_[bp.e0 + m];
      if (sleep && wake > pab) {  // asleep: not touching
        g.valid = false;
        pmin = std::min(pmin, wake);
        continue;
      }
      double gap = 0;
      ++evaluated;
      g.valid = edge_closest(econ_[bp.e0 + m], &g.pa, &g.pb, &g.d2, &gap) && g.d2 < rsum * rsum;
      wake = g.valid ? 0.0 : pab + gap - slack;
      pmin = std::min(pmin, wake);
    }
    for (int k = bp.v0; k < bp.v1; ++k) {
      VertexContact& c = vcon_[k];
      double& wake = vwake_[k];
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
          EdgeContact& e = econ_[bp.e0 + m];
          const int mine = c.i == e.i ? e.ea : e.eb, theirs = c.i == e.i ? e.eb : e.ea;
          if (theirs != feature || (edge_[mine][0] != c.vertex && edge_[mine][1] != c.vertex))
            continue;
          // Only when the crossing is on this vertex's half of its edge: for two
          // nearly parallel edges along each other, the vertex contact at the far
          // end stays, so the line contact keeps two points as its edges turn
          // from parallel (two vertex contacts) to crossing.
          const Vec3& m0 = wv_[edge_[mine][0]];
          const Vec3 dm = wv_[edge_[mine][1]] - m0;
          const double s_half = ((c.i == e.i ? egeom[m].pa : egeom[m].pb) - m0).dot(dm) / dm.squaredNorm();
          if ((edge_[mine][0] == c.vertex) != (s_half < 0.5)) continue;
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
      const Vec3 f = contact_force(c, wv_[c.vertex], pb, d2, &ti, &tj, &bad);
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
      EdgeContact& c = econ_[bp.e0 + m];
      const EdgeGeom& g = egeom[m];
      if (!g.valid) {
        c.active = 0;
        c.ft.setZero();
        continue;
      }
      fb += contact_force(c, g.pa, g.pb, g.d2, &ta, &tb, &bad);
      pair_active += c.active;
    }
    active += pair_active;
    pwake_[p] = pair_active > 0 ? 0.0 : pmin;
    bp.live = pair_active > 0;
    bp.sep_face = bp.live ? -1 : find_separating_face(bp.a, bp.b, rsum);
    pf_[p] = fb;
    pta_[p] = ta;
    ptb_[p] = tb;
    if (bad > 0) {
      excessive += bad;
      first_bad = std::min(first_bad, p);
    }
  }
  stats_.active_contacts = active;
  profile_.contacts_listed += static_cast<std::int64_t>(vcon_.size() + econ_.size());
  profile_.contacts_evaluated += evaluated;
  if (excessive > 0) {
    std::ostringstream os;
    const BodyPair& bp = pairs_[first_bad];
    os << "overlap deeper than " << settings_.max_overlap_fraction
       << " x the rounding radius between bodies " << bp.a << " and " << bp.b;
    if (diag_.first_step < 0) {
      // The deepest sub-element contact of that pair, for the message.
      const double rsum = radius_[bp.a] + radius_[bp.b];
      double deepest = -1;
      std::string what;
      static const char* kKind[] = {"vertex-vertex", "vertex-edge", "vertex-face"};
      for (int k = bp.v0; k < bp.v1; ++k) {
        CorePoint cp;
        std::uint16_t hint = vcon_[k].last_face;
        if (!evaluate_vertex(vcon_[k], core, &hint, &cp)) continue;
        const double ov = rsum - std::sqrt(cp.dist2);
        if (ov > deepest) {
          deepest = ov;
          what = std::string(kKind[static_cast<int>(cp.kind)]) + " contact of vertex " +
                 std::to_string(vcon_[k].vertex - voff_[vcon_[k].i]) + " of body " +
                 std::to_string(vcon_[k].i);
        }
      }
      for (int k = bp.e0; k < bp.e1; ++k) {
        Vec3 pa, pb;
        double d2;
        if (!edge_closest(econ_[k], &pa, &pb, &d2)) continue;
        const double ov = rsum - std::sqrt(d2);
        if (ov > deepest) {
          deepest = ov;
          what = "edge-edge contact";
        }
      }
      if (deepest > 0) os << ": " << deepest << " m, " << what << " (r = " << radius_[bp.a] << " m)";
    }
    note_problem(&diag_.excessive_overlaps, excessive, os.str());
  }
}

ContactCounts World::contact_counts() const {
  ContactCounts n;
  n.listed_vertex = static_cast<std::int64_t>(vcon_.size());
  n.listed_edge = static_cast<std::int64_t>(econ_.size());
  n.listed_wall = static_cast<std::int64_t>(wall_contacts_.size());
  for (const VertexContact& c : vcon_) {
    if (!c.active) continue;
    if (c.kind == FeatureKind::vertex) ++n.active_vv;
    else if (c.kind == FeatureKind::edge) ++n.active_ve;
    else ++n.active_vf;
  }
  for (const EdgeContact& c : econ_) n.active_ee += c.active;
  for (const WallContact& c : wall_contacts_) n.active_wall += c.active;
  return n;
}

double World::wall_overlap(const WallContact& c, Vec3* normal) const {
  const Wall& w = walls_[c.wall];
  const double r = radius_[c.body];
  const Vec3& p = wv_[c.vertex];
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
    const double ov = radius_[i] + radius_[j] - std::sqrt(dist2);
    if (ov > rel_tol * std::min(radius_[i], radius_[j]))
      out.push_back({std::min(i, j), std::max(i, j), ov});
  };
  const CoreFeatures core = core_features();
  for (const VertexContact& c : vcon_) {
    // As in the force loop, a pair of vertex spheres counts once.
    std::uint16_t hint = c.last_face;
    if (CorePoint cp; evaluate_vertex(c, core, &hint, &cp)) check(c.i, c.j, cp.dist2);
  }
  for (const EdgeContact& c : econ_) {
    Vec3 pa, pb;
    double d2;
    if (edge_closest(c, &pa, &pb, &d2)) check(c.i, c.j, d2);
  }
  for (const WallContact& c : wall_contacts_) {
    Vec3 nrm;
    const double ov = wall_overlap(c, &nrm);
    if (ov > rel_tol * radius_[c.body]) out.push_back({c.body, -1 - c.wall, ov});
  }
  return out;
}

void World::compute_wall_forces() {
  const int nc = static_cast<int>(wall_contacts_.size());
  const double dt = spring_dt_;
  const ContactLawParams law{settings_.kn, settings_.kt, settings_.wall_friction,
                             2 * settings_.normal_damping};
  const double frac = settings_.max_overlap_fraction;
  std::int64_t active = 0, excessive = 0;
  int first_bad = std::numeric_limits<int>::max();
#pragma omp parallel for schedule(static) reduction(+ : active, excessive) reduction(min : first_bad) if (nc >= settings_.parallel_min)
  for (int k = 0; k < nc; ++k) {
    WallContact& c = wall_contacts_[k];
    const Wall& w = walls_[c.wall];
    const int b = c.body;
    const double r = radius_[b];
    const Vec3& p = wv_[c.vertex];
    Vec3 nrm;
    const double gap = -wall_overlap(c, &nrm);
    if (!(gap < 0)) {
      c.active = 0;
      c.ft.setZero();
      wf_[k].setZero();
      wt_[k].setZero();
      continue;
    }
    const double overlap = -gap;
    const Vec3 pc = p + (r - 0.5 * overlap) * nrm;
    const Vec3 a = pc - x_[b];
    // Wall velocity relative to the body point, i.e. the wall plays body j.
    const Vec3 vrel = w.velocity - (v_[b] + omega_[b].cross(a));
    // The law returns the force on the wall; the body takes its opposite. The
    // history ft is stored as the force on the body, hence the sign flips.
    Vec3 ft_wall = -c.ft;
    const Vec3 f_wall =
        frictional_contact_force(nrm, overlap, vrel, normal_dashpot(law, mass_[b]), dt, law, ft_wall);
    c.ft = -ft_wall;
    c.active = 1;
    ++active;
    wf_[k] = -f_wall;
    wt_[k] = a.cross(-f_wall);
    if (overlap > frac * r) {
      ++excessive;
      first_bad = std::min(first_bad, k);
    }
  }
  stats_.active_contacts += active;
  if (excessive > 0) {
    std::ostringstream os;
    os << "overlap deeper than " << frac << " x the rounding radius between body "
       << wall_contacts_[first_bad].body << " and wall '" << walls_[wall_contacts_[first_bad].wall].name
       << "'";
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
    for (int e = body_pstart_[b]; e < body_pstart_[b + 1]; ++e) {
      const int entry = body_pentries_[e];
      const int k = entry >> 1;
      if (entry & 1) {
        f += pf_[k];
        t += ptb_[k];
      } else {
        f -= pf_[k];
        t += pta_[k];
      }
    }
    for (int k = body_wstart_[b]; k < body_wstart_[b + 1]; ++k) {
      f += wf_[k];
      t += wt_[k];
    }
    for (int e = body_bstart_[b]; e < body_bstart_[b + 1]; ++e) {
      const int entry = body_bentries_[e];
      const int k = entry >> 1;
      if (entry & 1) {
        f += bf_[k];
        t += btb_[k];
      } else {
        f -= bf_[k];
        t += bta_[k];
      }
    }
    fc_[b] = f;
    tc_[b] = t;
    if (driven_[b]) {
      force_[b] = f;
      torque_[b] = t;
      continue;
    }
    f += mass_[b] * g;
    if (alpha > 0) {
      // Cundall's numerical damping: each resultant component is reduced by
      // alpha |F_k| against the velocity component (Cundall & Strack 1979).
      for (int k = 0; k < 3; ++k) {
        f[k] -= alpha * std::abs(f[k]) * (v_[b][k] > 0 ? 1.0 : (v_[b][k] < 0 ? -1.0 : 0.0));
        t[k] -= alpha * std::abs(t[k]) * (omega_[b][k] > 0 ? 1.0 : (omega_[b][k] < 0 ? -1.0 : 0.0));
      }
    }
    force_[b] = f;
    torque_[b] = t;
  }
  // Reactions on the walls, summed in contact order.
  for (Wall& w : walls_) w.force.setZero();
  for (size_t k = 0; k < wall_contacts_.size(); ++k) walls_[wall_contacts_[k].wall].force -= wf_[k];
}

}  // namespace tube
