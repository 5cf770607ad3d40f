// The narrow phase of the World's neighbour list (stages of
// World::rebuild_neighbor_list, world/neighbor_list.cpp): for each body pair of
// the broad phase, the vertex contacts (a vertex sphere of one body with the
// candidate faces, edges and vertices of the other within reach) and the edge
// contacts; and for every free body, its vertices near a wall.
#include <algorithm>

#include "collision/distance.hpp"
#include "world/listing.hpp"
#include "world/world.hpp"

namespace tube {

World::Listing World::narrow_phase(const std::vector<std::array<int, 2>>& pairs,
                                   const Relisting& relisted, const Capsules& caps,
                                   double skin) const {
  // Each thread takes a contiguous block of pairs; the blocks are concatenated
  // in order, so the lists are the same whatever the number of threads. A
  // pair's skin is sp = s + m_a + m_b (select_relisted).
  const std::vector<double>& moved = relisted.moved;
  const std::vector<Vec3>& cap0 = caps.c0;
  const std::vector<Vec3>& cap1 = caps.c1;
  const std::vector<double>& capr = caps.r;
  const int np = static_cast<int>(pairs.size());
  const int nt = listing::threads_for(np, settings_.parallel_min);
  std::vector<PerThread<Listing>> parts(nt);  // a cache line each (state.hpp)
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int p0 = static_cast<int>(static_cast<long long>(np) * t / nt);
    const int p1 = static_cast<int>(static_cast<long long>(np) * (t + 1) / nt);
    Listing& out = parts[t].v;
    std::vector<int> va, vb, ea, eb;
    auto near_vertices = [&](int self, int other, double sp, std::vector<int>& out_v) {
      out_v.clear();
      const double reach = model_.bound[other] + model_.radius[self] + sp;
      const double creach = capr[other] + model_.radius[self] + sp;
      const int nv = static_cast<int>(model_.shapes[model_.shape[self]].vertices.size());
      for (int k = 0; k < nv; ++k) {
        const int g = model_.voff[self] + k;
        if ((scratch_.wv[g] - state_.x[other]).squaredNorm() < reach * reach &&
            point_segment_dist2(scratch_.wv[g], cap0[other], cap1[other]) < creach * creach)
          out_v.push_back(g);
      }
    };
    auto near_edges = [&](int self, int other, double sp, std::vector<int>& out_e) {
      out_e.clear();
      const double reach = model_.bound[other] + model_.radius[self] + sp;
      const double creach = capr[other] + model_.radius[self] + sp;
      const int ne = static_cast<int>(model_.shapes[model_.shape[self]].edges.size());
      for (int k = 0; k < ne; ++k) {
        const int g = model_.eoff[self] + k;
        const Vec3& e0 = scratch_.wv[model_.edge[g][0]];
        const Vec3& e1 = scratch_.wv[model_.edge[g][1]];
        if (point_segment_dist2(state_.x[other], e0, e1) < reach * reach &&
            segment_segment_dist2(e0, e1, cap0[other], cap1[other]) < creach * creach)
          out_e.push_back(g);
      }
    };
    // One vertex contact per vertex of `self` near `other`, with the features of
    // `other` within reach as candidates.
    auto vertex_contacts = [&](int self, int other, const std::vector<int>& verts,
                               const std::vector<int>& other_edges, double cut2) {
      const Shape& so = model_.shapes[model_.shape[other]];
      const double plane_cut2 = cut2 * (1 + 1e-9);
      for (int g : verts) {
        const Vec3& p = scratch_.wv[g];
        const int start = static_cast<int>(out.cand.size());
        int nf = 0, ne = 0, nv = 0;
        for (size_t k = 0; k < so.faces.size(); ++k) {
          const int gf = model_.foff[other] + static_cast<int>(k);
          // The distance to a face is at least the distance to its plane.
          const double h = scratch_.fw[gf].n.dot(p) - scratch_.fw[gf].d;
          if (h * h > plane_cut2) continue;
          if (point_polygon_dist2(p, scratch_.wv.data(), &model_.fidx[model_.fstart[gf]],
                                  model_.fcount[gf], scratch_.fw[gf].n) < cut2) {
            out.cand.push_back(gf);
            ++nf;
          }
        }
        for (int ge : other_edges) {
          if (point_segment_dist2(p, scratch_.wv[model_.edge[ge][0]],
                                  scratch_.wv[model_.edge[ge][1]]) < cut2) {
            out.cand.push_back(ge);
            ++ne;
          }
        }
        if (so.edges.empty()) {  // a body without edges (a sphere): its vertices
          for (size_t k = 0; k < so.vertices.size(); ++k) {
            const int gv = model_.voff[other] + static_cast<int>(k);
            if ((scratch_.wv[gv] - p).squaredNorm() < cut2) {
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
      const double cut = model_.radius[a] + model_.radius[b] + sp;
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
          if (edge_pair_may_touch(scratch_.wv[model_.edge[ga][0]], scratch_.wv[model_.edge[ga][1]],
                                  scratch_.wv[model_.edge[gb][0]], scratch_.wv[model_.edge[gb][1]],
                                  cut2, edge_margin)) {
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
  Listing fresh;
  for (PerThread<Listing>& slot : parts) {
    Listing& part = slot.v;
    const int dv = static_cast<int>(fresh.vc.size()), de = static_cast<int>(fresh.ec.size());
    const int dc = static_cast<int>(fresh.cand.size());
    for (BodyPair bp : part.pairs) {
      bp.v0 += dv;
      bp.v1 += dv;
      bp.e0 += de;
      bp.e1 += de;
      fresh.pairs.push_back(bp);
    }
    for (VertexContact c : part.vc) {
      c.cand += dc;
      fresh.vc.push_back(c);
    }
    fresh.ec.insert(fresh.ec.end(), part.ec.begin(), part.ec.end());
    fresh.cand.insert(fresh.cand.end(), part.cand.begin(), part.cand.end());
  }
  return fresh;
}

std::vector<WallContact> World::list_wall_contacts(const Relisting& relisted, double skin) const {
  // Every vertex of a free body that is within s + m_b of a wall.
  const std::vector<double>& moved = relisted.moved;
  const int n = body_count();
  return listing::collect_in_order<WallContact>(
      n, settings_.parallel_min, [&](int b0, int b1, auto& out) {
        for (int b = b0; b < b1; ++b) {
          if (model_.driven[b]) continue;
          const Shape& s = model_.shapes[model_.shape[b]];
          const double sw = skin + moved[b];
          for (size_t w = 0; w < walls_.size(); ++w) {
            const Wall& wl = walls_[w];
            auto gap = [&](const Vec3& p, double r) {  // distance from the wall surface (m)
              if (wl.kind == Wall::Kind::plane) return wl.normal.dot(p - wl.point) - r;
              const Vec3 d = p - wl.point;
              return wl.radius - (d - d.dot(wl.axis) * wl.axis).norm() - r;
            };
            if (gap(state_.x[b], model_.bound[b]) >= sw) continue;
            for (size_t k = 0; k < s.vertices.size(); ++k) {
              const int g = model_.voff[b] + static_cast<int>(k);
              if (gap(scratch_.wv[g], model_.radius[b]) < sw) {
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
}

}  // namespace tube
