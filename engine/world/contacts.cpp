// Neighbour list (broad and narrow phase) and contact forces of the World.
//
// Two-level Verlet list, as in Rockable: body pairs whose bounding spheres are
// closer than the skin, then, for each pair, the sub-element pairs (vertex-vertex,
// vertex-edge, vertex-face, edge-edge) whose core features are closer than
// r_i + r_j + skin. The list is rebuilt only when some pair of bodies may have
// closed the skin since it was listed (a conservative bound on the motion of
// every feature), so no contact can appear unseen between rebuilds, and a
// rebuild lists anew only the bodies that have moved (rebuild_neighbor_list).
// Tangential spring history is keyed by the feature pair and carried across
// rebuilds.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <tuple>

#include <omp.h>

#include "collision/distance.hpp"
#include "law/contact_law.hpp"
#include "world/world.hpp"

namespace tube {

namespace {

// Identities of contacts, for carrying the tangential history over a rebuild:
// a vertex contact is (vertex, other body), an edge contact (edge, edge).
inline std::uint64_t pack(std::int32_t x, std::int32_t y) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32) |
         static_cast<std::uint32_t>(y);
}
// Run body(begin, end, out) over [0, n) in contiguous blocks, one per thread, and
// concatenate the per-thread outputs in block order: the result is the same as a
// serial loop's, whatever the number of threads.
template <class T, class F>
std::vector<T> collect_in_order(int n, int parallel_min, F body) {
  const int nt = n < parallel_min ? 1 : std::max(1, std::min(omp_get_max_threads(), n));
  std::vector<std::vector<T>> parts(nt);
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int b = static_cast<int>(static_cast<long long>(n) * t / nt);
    const int e = static_cast<int>(static_cast<long long>(n) * (t + 1) / nt);
    body(b, e, parts[t]);
  }
  size_t total = 0;
  for (auto& p : parts) total += p.size();
  std::vector<T> out;
  out.reserve(total);
  for (auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// The largest and second largest of the values f(0), ..., f(n - 1) (0 when fewer).
template <class F>
std::pair<double, double> two_largest(int n, F f) {
  double d1 = 0, d2 = 0;
  for (int i = 0; i < n; ++i) {
    const double d = f(i);
    if (d > d1) {
      d2 = d1;
      d1 = d;
    } else if (d > d2) {
      d2 = d;
    }
  }
  return {d1, d2};
}

}  // namespace

double World::motion_bound(int b) const {
  // |dx| + the largest displacement a rotation by theta gives a point at most
  // `bound` from the centre: the chord 2 bound sin(theta / 2) = 2 bound |dq.vec|
  // (dq the rotation since the rebuild, a unit quaternion): no trigonometry.
  const Quat dq = q_[b] * q_ref_[b].conjugate();
  return (x_[b] - x_ref_[b]).norm() + 2 * bound_[b] * dq.vec().norm();
}

bool World::neighbor_list_stale() const {
  // Any two bodies approach each other by at most the sum of their motions, and
  // a body and a wall by the sum of theirs: the list holds while the two largest
  // body motions (or the largest body and wall motions) add up to less than the
  // skin. motion_ is filled by the drift stage of step().
  const auto [d1, d2] = two_largest(static_cast<int>(motion_.size()), [&](int b) { return motion_[b]; });
  double dw = 0;
  for (size_t w = 0; w < walls_.size(); ++w) dw = std::max(dw, (walls_[w].point - wall_ref_[w]).norm());
  return d1 + std::max(d2, dw) >= skin_;
}

void World::build_pair_cache(double skin) {
  // The cache's own skin: wide enough to serve many rebuilds (a tenth of the
  // largest bounding diameter), and always wider than the list's skin.
  const int n = body_count();
  double bmax = 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (int b = 0; b < n; ++b) {
    bmax = std::max(bmax, bound_[b]);
    lo = lo.cwiseMin(x_[b]);
    hi = hi.cwiseMax(x_[b]);
  }
  const double pskin = skin + std::max(skin, 0.2 * bmax);
  double cell = 2 * bmax + pskin;
  std::array<long long, 3> dims{1, 1, 1};
  if (n > 0) {
    // Grow the cell until the grid has at most ~4 cells per body.
    for (;;) {
      for (int k = 0; k < 3; ++k) dims[k] = static_cast<long long>((hi[k] - lo[k]) / cell) + 1;
      if (dims[0] * dims[1] * dims[2] <= 4LL * n + 64) break;
      cell *= 1.5;
    }
  }
  const long long ncell = dims[0] * dims[1] * dims[2];
  std::vector<std::array<int, 3>> bc(n);
  std::vector<int> cstart(ncell + 1, 0), cbody(n);
  auto cell_of = [&](const std::array<int, 3>& c) {
    return (static_cast<long long>(c[2]) * dims[1] + c[1]) * dims[0] + c[0];
  };
  for (int b = 0; b < n; ++b) {
    for (int k = 0; k < 3; ++k) {
      bc[b][k] = std::min(static_cast<int>((x_[b][k] - lo[k]) / cell), static_cast<int>(dims[k] - 1));
    }
    ++cstart[cell_of(bc[b]) + 1];
  }
  for (long long c = 0; c < ncell; ++c) cstart[c + 1] += cstart[c];
  {
    std::vector<int> fill(cstart.begin(), cstart.end() - 1);
    for (int b = 0; b < n; ++b) cbody[fill[cell_of(bc[b])]++] = b;
  }
  pair_cache_ = collect_in_order<std::array<int, 2>>(n, settings_.parallel_min, [&](int b0, int b1, auto& out) {
    std::vector<int> js;
    for (int i = b0; i < b1; ++i) {
      js.clear();
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const std::array<int, 3> c{bc[i][0] + dx, bc[i][1] + dy, bc[i][2] + dz};
            if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= dims[0] || c[1] >= dims[1] ||
                c[2] >= dims[2])
              continue;
            const long long id = cell_of(c);
            for (int s = cstart[id]; s < cstart[id + 1]; ++s) {
              const int j = cbody[s];
              if (j <= i) continue;
              if (driven_[i] && driven_[j]) continue;  // imposed motions: no forces needed
              const double reach = bound_[i] + bound_[j] + pskin;
              if ((x_[i] - x_[j]).squaredNorm() < reach * reach) js.push_back(j);
            }
          }
      std::sort(js.begin(), js.end());
      for (int j : js) out.push_back({i, j});
    }
  });
  x_pairs_ = x_;
  pair_skin_ = pskin;
  ++profile_.pair_cache_builds;
}

void World::rebuild_neighbor_list() {
  if (!bonds_indexed_) index_bonds();
  const int n = body_count();
  if (skin_ <= 0) {
    if (settings_.neighbor_skin > 0) {
      skin_ = settings_.neighbor_skin;
    } else {
      double rmin = std::numeric_limits<double>::infinity();
      for (int b = 0; b < n; ++b) rmin = std::min(rmin, radius_[b]);
      skin_ = n > 0 ? 0.2 * rmin : 0;
    }
  }
  const double skin = skin_;

  // --- which bodies are listed anew -------------------------------------------
  // A rebuild lists anew only the bodies that have moved: those whose motion
  // since their own reference state (motion_bound) exceeds f x the skin s
  // (f = WorldSettings::relist_fraction), and both bodies of every interface
  // that broke (their pair joins the contact search). The other bodies keep
  // their references, and every pair of two of them keeps its contacts as they
  // were listed. That is safe because a pair (a, b) is listed at time T with the
  // skin s + m_a(T) + m_b(T), m the motion from each body's own reference (0 for
  // a body listed anew). Since T, any two of their features have come closer by
  // at most m_a(T -> t) + m_b(T -> t) <= m_a(t) + m_a(T) + m_b(t) + m_b(T) (the
  // triangle inequality; the rotation chord 2 sin(theta / 2) is subadditive
  // too), so no feature pair left out at T can touch while m_a(t) + m_b(t) < s,
  // which the staleness test (neighbor_list_stale) checks for all pairs at once.
  // The same holds for the pairs the broad phase left out at T, and for the
  // walls (listed anew at every rebuild, with the skin s + m_b against walls
  // that have not moved since). After a rebuild every kept body has m <= f s, so
  // the next rebuild is at least (1 - 2 f) s of motion away. The lists differ
  // from those of a full rebuild only by contacts that cannot touch, in the same
  // order, so results are the same bits (Neighbor.PartialRebuildsAndContactSleepGiveTheSameBits).
  const double relist = std::min(settings_.relist_fraction, 0.45);
  const bool full = relist < 0 || x_ref_.size() != static_cast<size_t>(n) ||
                    q_ref_.size() != static_cast<size_t>(n) || (relist_ && relist_bodies_.empty());
  std::vector<std::uint8_t> anew(n, 1);
  std::vector<double> moved(n, 0.0);  // m_b: 0 for the bodies listed anew (m)
  if (!full) {
    for (int b = 0; b < n; ++b) {
      const double m = motion_bound(b);
      if (m <= relist * skin) {
        anew[b] = 0;
        moved[b] = m;
      }
    }
    for (int b : relist_bodies_) {
      anew[b] = 1;
      moved[b] = 0;
    }
  }
  relist_bodies_.clear();
  const double mmax = n > 0 ? *std::max_element(moved.begin(), moved.end()) : 0.0;
  profile_.relisted_bodies += std::count(anew.begin(), anew.end(), std::uint8_t{1});

  // --- broad phase: body pairs with a body listed anew ------------------------
  // Each body's capsule in the world frame (CoreCapsule): segment cap0..cap1 and
  // radius capr (core radius + rounding radius). Every test below that uses it
  // only drops features that the exact distance tests of the narrow phase would
  // drop too (the core lies in its capsule), so the lists are the same as with
  // the bounding spheres alone, in the same order: only cheaper to build.
  std::vector<Vec3> cap0(n), cap1(n);
  std::vector<double> capr(n);
  for (int b = 0; b < n; ++b) {
    const CoreCapsule& c = shape_capsule_[shape_[b]];
    const Vec3 mid = x_[b] + q_[b] * c.centre, half = q_[b] * c.half;
    cap0[b] = mid - half;
    cap1[b] = mid + half;
    capr[b] = c.core_radius * (1 + 1e-9) + radius_[b];
  }
  // The body-pair cache (pair_cache_) holds every pair whose bounding spheres
  // can be within s + mmax now if no two centres have moved more than
  // pair_skin_ - s - mmax in total since it was built (rotation moves no
  // centre); otherwise it is built again from a uniform grid of cells.
  {
    const double reach_skin = skin + mmax;
    bool fresh = x_pairs_.size() == static_cast<size_t>(n) && pair_skin_ > reach_skin;
    if (fresh) {
      const auto [d1, d2] = two_largest(n, [&](int b) { return (x_[b] - x_pairs_[b]).norm(); });
      fresh = d1 + d2 < pair_skin_ - reach_skin;
    }
    if (!fresh) build_pair_cache(reach_skin);
  }
  const auto pairs = collect_in_order<std::array<int, 2>>(
      static_cast<int>(pair_cache_.size()), settings_.parallel_min, [&](int k0, int k1, auto& out) {
        for (int k = k0; k < k1; ++k) {
          const int i = pair_cache_[k][0], j = pair_cache_[k][1];
          if (!anew[i] && !anew[j]) continue;  // kept as listed
          if (same_group(i, j)) continue;      // one rigid body
          const double sp = skin + moved[i] + moved[j];
          const double reach = bound_[i] + bound_[j] + sp;
          if (!((x_[i] - x_[j]).squaredNorm() < reach * reach)) continue;
          if (bonded(i, j)) continue;  // the bonds carry the pair's interaction
          const double creach = capr[i] + capr[j] + sp;
          if (segment_segment_dist2(cap0[i], cap1[i], cap0[j], cap1[j]) < creach * creach)
            out.push_back({i, j});
        }
      });

  // --- narrow phase: vertex contacts and edge contacts of each pair ----------
  // Each thread takes a contiguous block of pairs; the blocks are concatenated
  // in order, so the lists are the same whatever the number of threads. A
  // pair's skin is sp = s + m_a + m_b (above).
  struct Part {
    std::vector<BodyPair> pairs;
    std::vector<VertexContact> vc;
    std::vector<EdgeContact> ec;
    std::vector<std::int32_t> cand;
  };
  const int np = static_cast<int>(pairs.size());
  const int nt = np < settings_.parallel_min ? 1 : std::max(1, std::min(omp_get_max_threads(), np));
  std::vector<Part> parts(nt);
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int p0 = static_cast<int>(static_cast<long long>(np) * t / nt);
    const int p1 = static_cast<int>(static_cast<long long>(np) * (t + 1) / nt);
    Part& out = parts[t];
    std::vector<int> va, vb, ea, eb;
    auto near_vertices = [&](int self, int other, double sp, std::vector<int>& out_v) {
      out_v.clear();
      const double reach = bound_[other] + radius_[self] + sp;
      const double creach = capr[other] + radius_[self] + sp;
      const int nv = static_cast<int>(shapes_[shape_[self]].vertices.size());
      for (int k = 0; k < nv; ++k) {
        const int g = voff_[self] + k;
        if ((wv_[g] - x_[other]).squaredNorm() < reach * reach &&
            point_segment_dist2(wv_[g], cap0[other], cap1[other]) < creach * creach)
          out_v.push_back(g);
      }
    };
    auto near_edges = [&](int self, int other, double sp, std::vector<int>& out_e) {
      out_e.clear();
      const double reach = bound_[other] + radius_[self] + sp;
      const double creach = capr[other] + radius_[self] + sp;
      const int ne = static_cast<int>(shapes_[shape_[self]].edges.size());
      for (int k = 0; k < ne; ++k) {
        const int g = eoff_[self] + k;
        const Vec3& e0 = wv_[edge_[g][0]];
        const Vec3& e1 = wv_[edge_[g][1]];
        if (point_segment_dist2(x_[other], e0, e1) < reach * reach &&
            segment_segment_dist2(e0, e1, cap0[other], cap1[other]) < creach * creach)
          out_e.push_back(g);
      }
    };
    // One vertex contact per vertex of `self` near `other`, with the features of
    // `other` within reach as candidates.
    auto vertex_contacts = [&](int self, int other, const std::vector<int>& verts,
                               const std::vector<int>& other_edges, double cut2) {
      const Shape& so = shapes_[shape_[other]];
      const double plane_cut2 = cut2 * (1 + 1e-9);
      for (int g : verts) {
        const Vec3& p = wv_[g];
        const int start = static_cast<int>(out.cand.size());
        int nf = 0, ne = 0, nv = 0;
        for (size_t k = 0; k < so.faces.size(); ++k) {
          const int gf = foff_[other] + static_cast<int>(k);
          // The distance to a face is at least the distance to its plane.
          const double h = fw_[gf].n.dot(p) - fw_[gf].d;
          if (h * h > plane_cut2) continue;
          if (point_polygon_dist2(p, wv_.data(), &fidx_[fstart_[gf]], fcount_[gf], fw_[gf].n) < cut2) {
            out.cand.push_back(gf);
            ++nf;
          }
        }
        for (int ge : other_edges) {
          if (point_segment_dist2(p, wv_[edge_[ge][0]], wv_[edge_[ge][1]]) < cut2) {
            out.cand.push_back(ge);
            ++ne;
          }
        }
        if (so.edges.empty()) {  // a body without edges (a sphere): its vertices
          for (size_t k = 0; k < so.vertices.size(); ++k) {
            const int gv = voff_[other] + static_cast<int>(k);
            if ((wv_[gv] - p).squaredNorm() < cut2) {
              out.cand.push_back(gv);
              ++nv;
            }
          }
        }
        if (nf + ne + nv == 0) continue;
        VertexContact c;
        c.vertex = g;
        c.i = self;
        c.j = other;
        c.cand = start;
        c.nface = static_cast<std::uint16_t>(nf);
        c.nedge = static_cast<std::uint16_t>(ne);
        c.nvert = static_cast<std::uint16_t>(nv);
        c.active = 0;
        c.kind = FeatureKind::vertex;
        c.last_face = 0;
        c.ft = Vec3::Zero();
        out.vc.push_back(c);
      }
    };
    for (int p = p0; p < p1; ++p) {
      const int a = pairs[p][0], b = pairs[p][1];
      // Motion of any point of either edge relative to the other until the
      // pair's next listing: at most its skin (translation and rotation both
      // count in it).
      const double sp = skin + moved[a] + moved[b];
      const double edge_margin = sp;
      const double cut = radius_[a] + radius_[b] + sp;
      const double cut2 = cut * cut;
      near_vertices(a, b, sp, va);
      near_vertices(b, a, sp, vb);
      near_edges(a, b, sp, ea);
      near_edges(b, a, sp, eb);
      BodyPair bp;
      bp.a = a;
      bp.b = b;
      bp.v0 = static_cast<int>(out.vc.size());
      vertex_contacts(a, b, va, eb, cut2);
      vertex_contacts(b, a, vb, ea, cut2);
      bp.v1 = static_cast<int>(out.vc.size());
      bp.e0 = static_cast<int>(out.ec.size());
      for (int ga : ea)
        for (int gb : eb)
          if (edge_pair_may_touch(wv_[edge_[ga][0]], wv_[edge_[ga][1]], wv_[edge_[gb][0]],
                                  wv_[edge_[gb][1]], cut2, edge_margin)) {
            EdgeContact c;
            c.ea = ga;
            c.eb = gb;
            c.i = a;
            c.j = b;
            c.active = 0;
            c.ft = Vec3::Zero();
            out.ec.push_back(c);
          }
      bp.e1 = static_cast<int>(out.ec.size());
      if (bp.v1 > bp.v0 || bp.e1 > bp.e0) out.pairs.push_back(bp);
    }
  }
  // The new pairs, in pair order (the threads' blocks concatenated).
  std::vector<BodyPair> fresh_pairs;
  std::vector<VertexContact> fresh_vc;
  std::vector<EdgeContact> fresh_ec;
  std::vector<std::int32_t> fresh_cand;
  for (Part& part : parts) {
    const int dv = static_cast<int>(fresh_vc.size()), de = static_cast<int>(fresh_ec.size());
    const int dc = static_cast<int>(fresh_cand.size());
    for (BodyPair bp : part.pairs) {
      bp.v0 += dv;
      bp.v1 += dv;
      bp.e0 += de;
      bp.e1 += de;
      fresh_pairs.push_back(bp);
    }
    for (VertexContact c : part.vc) {
      c.cand += dc;
      fresh_vc.push_back(c);
    }
    fresh_ec.insert(fresh_ec.end(), part.ec.begin(), part.ec.end());
    fresh_cand.insert(fresh_cand.end(), part.cand.begin(), part.cand.end());
  }

  // --- merge: the kept pairs and the new ones, in pair order (a, b) -----------
  // A pair listed anew takes over the tangential history (ft, active, kind) of
  // the contacts of the same identity in its old listing: vertex contacts by
  // vertex, edge contacts by (edge of a, edge of b), both in ascending order in
  // each pair. Active contacts of a dropped listing that the new one lacks are
  // counted as lost.
  std::vector<BodyPair> new_pairs;
  std::vector<VertexContact> new_vc;
  std::vector<EdgeContact> new_ec;
  std::vector<std::int32_t> new_cand;
  new_pairs.reserve(pairs_.size() + fresh_pairs.size());
  new_vc.reserve(vcon_.size() + fresh_vc.size());
  new_ec.reserve(econ_.size() + fresh_ec.size());
  new_cand.reserve(cand_.size() + fresh_cand.size());
  std::int64_t expected = 0, found = 0;
  // The sleep state (path_, wakes) of the kept pairs stays theirs; new listings
  // start awake.
  const bool sleep_ok = sleep_consistent();
  std::vector<double> new_vwake, new_ewake, new_pwake;
  new_vwake.reserve(new_vc.capacity());
  new_ewake.reserve(new_ec.capacity());
  new_pwake.reserve(new_pairs.capacity());
  auto append = [&](BodyPair bp, const std::vector<VertexContact>& vc,
                    const std::vector<EdgeContact>& ec, const std::vector<std::int32_t>& cand,
                    int kept) {  // kept: the pair's index in the old list, -1 for a new listing
    const int v0 = static_cast<int>(new_vc.size()), e0 = static_cast<int>(new_ec.size());
    const bool wakes = kept >= 0 && sleep_ok;
    for (int k = bp.v0; k < bp.v1; ++k) {
      VertexContact c = vc[k];
      const auto first = cand.begin() + c.cand;
      c.cand = static_cast<std::int32_t>(new_cand.size());
      new_cand.insert(new_cand.end(), first, first + (c.nface + c.nedge + c.nvert));
      new_vc.push_back(c);
      new_vwake.push_back(wakes ? vwake_[k] : 0.0);
    }
    new_ec.insert(new_ec.end(), ec.begin() + bp.e0, ec.begin() + bp.e1);
    for (int k = bp.e0; k < bp.e1; ++k) new_ewake.push_back(wakes ? ewake_[k] : 0.0);
    new_pwake.push_back(wakes ? pwake_[kept] : 0.0);
    bp.v0 = v0;
    bp.v1 = static_cast<int>(new_vc.size());
    bp.e0 = e0;
    bp.e1 = static_cast<int>(new_ec.size());
    new_pairs.push_back(bp);
  };
  auto carry = [&](const BodyPair& o) {  // o: the old listing of the pair just appended
    const BodyPair& bp = new_pairs.back();
    for (int k = o.v0; k < o.v1; ++k) expected += vcon_[k].active;
    for (int k = o.e0; k < o.e1; ++k) expected += econ_[k].active;
    int q = o.v0;
    for (int k = bp.v0; k < bp.v1 && q < o.v1; ++k) {
      VertexContact& c = new_vc[k];
      while (q < o.v1 && vcon_[q].vertex < c.vertex) ++q;
      if (q < o.v1 && vcon_[q].vertex == c.vertex && vcon_[q].active) {
        c.ft = vcon_[q].ft;
        c.active = 1;
        c.kind = vcon_[q].kind;
        ++found;
      }
    }
    q = o.e0;
    for (int k = bp.e0; k < bp.e1 && q < o.e1; ++k) {
      EdgeContact& c = new_ec[k];
      const std::uint64_t key = pack(c.ea, c.eb);
      while (q < o.e1 && pack(econ_[q].ea, econ_[q].eb) < key) ++q;
      if (q < o.e1 && pack(econ_[q].ea, econ_[q].eb) == key && econ_[q].active) {
        c.ft = econ_[q].ft;
        c.active = 1;
        ++found;
      }
    }
  };
  {
    auto pkey = [](const BodyPair& p) { return pack(p.a, p.b); };
    size_t io = 0, in = 0;
    const size_t no = pairs_.size(), nn = fresh_pairs.size();
    while (io < no || in < nn) {
      if (in == nn || (io < no && pkey(pairs_[io]) < pkey(fresh_pairs[in]))) {
        const int k = static_cast<int>(io++);
        const BodyPair& o = pairs_[k];
        if (!anew[o.a] && !anew[o.b]) {
          append(o, vcon_, econ_, cand_, k);  // kept as listed, hints and wakes included
        } else {                              // no longer listed
          for (int k = o.v0; k < o.v1; ++k) expected += vcon_[k].active;
          for (int k = o.e0; k < o.e1; ++k) expected += econ_[k].active;
        }
      } else if (io == no || pkey(fresh_pairs[in]) < pkey(pairs_[io])) {
        append(fresh_pairs[in++], fresh_vc, fresh_ec, fresh_cand, -1);
      } else {  // listed anew (a pair of two kept bodies is never in fresh_pairs)
        append(fresh_pairs[in++], fresh_vc, fresh_ec, fresh_cand, -1);
        carry(pairs_[io++]);
      }
    }
  }

  // --- walls: every vertex of a body that is within s + m_b of a wall --------
  auto new_wall = collect_in_order<WallContact>(n, settings_.parallel_min, [&](int b0, int b1, auto& out) {
    for (int b = b0; b < b1; ++b) {
      if (driven_[b]) continue;
      const Shape& s = shapes_[shape_[b]];
      const double sw = skin + moved[b];
      for (size_t w = 0; w < walls_.size(); ++w) {
        const Wall& wl = walls_[w];
        auto gap = [&](const Vec3& p, double r) {  // distance from the wall surface (m)
          if (wl.kind == Wall::Kind::plane) return wl.normal.dot(p - wl.point) - r;
          const Vec3 d = p - wl.point;
          return wl.radius - (d - d.dot(wl.axis) * wl.axis).norm() - r;
        };
        if (gap(x_[b], bound_[b]) >= sw) continue;
        for (size_t k = 0; k < s.vertices.size(); ++k) {
          const int g = voff_[b] + static_cast<int>(k);
          if (gap(wv_[g], radius_[b]) < sw) {
            WallContact c;
            c.body = b;
            c.vertex = g;
            c.wall = static_cast<int>(w);
            c.active = 0;
            c.ft = Vec3::Zero();
            out.push_back(c);
          }
        }
      }
    }
  });
  {
    // Both lists are in (body, wall, vertex) order: one merge carries the history.
    auto wless = [](const WallContact& x, const WallContact& y) {
      return std::tie(x.body, x.wall, x.vertex) < std::tie(y.body, y.wall, y.vertex);
    };
    for (const WallContact& c : wall_contacts_) expected += c.active;
    size_t q = 0;
    for (WallContact& c : new_wall) {
      while (q < wall_contacts_.size() && wless(wall_contacts_[q], c)) ++q;
      if (q == wall_contacts_.size()) break;
      const WallContact& o = wall_contacts_[q];
      if (o.body == c.body && o.wall == c.wall && o.vertex == c.vertex && o.active) {
        c.ft = o.ft;
        c.active = 1;
        ++found;
      }
    }
  }
  if (expected > found)
    note_problem(&diag_.lost_contacts, expected - found,
                 "active contacts dropped by a neighbour-list rebuild");
  pairs_ = std::move(new_pairs);
  vcon_ = std::move(new_vc);
  econ_ = std::move(new_ec);
  cand_ = std::move(new_cand);
  vwake_ = std::move(new_vwake);
  ewake_ = std::move(new_ewake);
  pwake_ = std::move(new_pwake);
  if (!sleep_ok) path_.assign(n, 0.0);  // every wake is 0: a fresh start
  wall_contacts_ = std::move(new_wall);
  pf_.assign(pairs_.size(), Vec3::Zero());
  pta_.assign(pairs_.size(), Vec3::Zero());
  ptb_.assign(pairs_.size(), Vec3::Zero());
  wf_.assign(wall_contacts_.size(), Vec3::Zero());
  wt_.assign(wall_contacts_.size(), Vec3::Zero());
  // --- per-body pair lists (CSR), in pair order -------------------------------
  body_pstart_.assign(n + 1, 0);
  for (const BodyPair& p : pairs_) {
    ++body_pstart_[p.a + 1];
    ++body_pstart_[p.b + 1];
  }
  for (int b = 0; b < n; ++b) body_pstart_[b + 1] += body_pstart_[b];
  body_pentries_.resize(body_pstart_[n]);
  {
    std::vector<int> fill(body_pstart_.begin(), body_pstart_.end() - 1);
    for (size_t k = 0; k < pairs_.size(); ++k) {
      body_pentries_[fill[pairs_[k].a]++] = static_cast<int>(2 * k);
      body_pentries_[fill[pairs_[k].b]++] = static_cast<int>(2 * k + 1);
    }
  }
  body_wstart_.assign(n + 1, 0);
  for (const WallContact& c : wall_contacts_) ++body_wstart_[c.body + 1];
  for (int b = 0; b < n; ++b) body_wstart_[b + 1] += body_wstart_[b];

  relist_ = false;
  x_ref_.resize(n);
  q_ref_.resize(n);
  for (int b = 0; b < n; ++b)
    if (anew[b]) {
      x_ref_[b] = x_[b];
      q_ref_[b] = q_[b];
    }
  motion_ = std::move(moved);
  wall_ref_.resize(walls_.size());
  for (size_t w = 0; w < walls_.size(); ++w) wall_ref_[w] = walls_[w].point;
  ++stats_.rebuilds;
  stats_.listed_pairs = static_cast<std::int64_t>(pairs_.size());
  stats_.listed_contacts =
      static_cast<std::int64_t>(vcon_.size() + econ_.size() + wall_contacts_.size());
}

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
