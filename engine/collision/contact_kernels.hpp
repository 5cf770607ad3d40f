// The narrow phase's kernels: what the world runs, pair kind by pair kind, as
// pure functions of explicit inputs (the world's feature arrays, read through a
// CoreFeatures view; no state is kept or hidden). All lengths in m, world frame.
//
// The table (Rockable dispatches the same four kinds):
//
//   pair kind      listed (neighbour list, distance.hpp)       contact (this file)
//   vertex-face    plane_height, then point_polygon_dist2      plane_height + vertex_face_indexed's
//                                                              prism test (interior rule)
//   vertex-edge    point_segment_dist2                         vertex_segment (interior: 0 < t < 1)
//   vertex-vertex  |b - a|^2 (a core without edges)            vertex_segment's end points, counted
//                                                              once: vertex_pair_mutual
//   edge-edge      segment_segment_dist2, edge_pair_may_touch  edge_edge_contact + edge_in_cone
//
// A vertex contact (one vertex of body i against the core of body j) runs the
// first three through vertex_core_point over its listed candidates: faces first
// (a convex core lies below each face plane, so one plane at a height >= r_i +
// r_j rules out the whole core, and a face whose prism holds the vertex gives
// the closest point of the core), then edges, then vertices. An edge contact
// runs the fourth. The listing kernels only decide what is listed (clamped
// distances within reach); the contact kernels decide what touches (interior
// rules, so that one overlap is counted once: see distance.hpp).
//
// Arithmetic: these are the expressions the world has always run, so moving
// them here changed no bit of any trajectory (Neighbor.* bits tests,
// bench/same_bits.sh). collision_contact_kernels_test checks them against the
// reference kernels of distance.hpp and brute force.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include "collision/distance.hpp"

namespace tube {

// Closest feature kinds of a vertex contact.
enum class FeatureKind : std::uint8_t { vertex = 0, edge = 1, face = 2 };

// An edge in the world frame: its start and its vector v1 - v0 side by side
// (the edge kernels read one place per edge instead of two vertices).
struct EdgeWorld {
  Vec3 a0, d;  // m
};
// A face plane in the world frame.
struct FaceWorld {
  Vec3 n;    // outward unit normal
  double d;  // plane offset n . x of its points (m)
};

// Read-only view of every core's features in the world frame (global indices).
struct CoreFeatures {
  const Vec3* vertex = nullptr;                    // positions (m)
  const EdgeWorld* edge = nullptr;
  const double* edge_len2 = nullptr;               // |d|^2 per edge (m^2)
  const std::array<int, 2>* edge_vertex = nullptr; // the two vertices of each edge
  const FaceWorld* face = nullptr;
  const int* face_start = nullptr;                 // face -> first of its vertices in face_vertex
  const int* face_count = nullptr;                 // face -> number of its vertices
  const int* face_vertex = nullptr;                // vertex indices, counter-clockwise
  const int* vertex_nbr_start = nullptr;           // vertex -> first neighbour in vertex_nbr (CSR)
  const int* vertex_nbr = nullptr;                 // neighbours along the core's edges
};

// Signed height of point a above a face plane (m).
inline double plane_height(const Vec3& a, const FaceWorld& f) { return f.n.dot(a) - f.d; }

// Point a against the segment b0 + t d, t in [0, 1] (len2 = |d|^2): the clamped
// closest point p, its squared distance, and whether it is strictly inside.
struct SegmentPoint {
  Vec3 p;           // m
  double dist2;     // |p - a|^2 (m^2)
  bool interior;    // 0 < t < 1 (vertex-edge's interior rule)
  bool at_start;    // clamped to t = 0 (else, when not interior, to t = 1)
};
inline SegmentPoint vertex_segment(const Vec3& a, const Vec3& b0, const Vec3& d, double len2) {
  const Vec3 w = a - b0;
  const double tn = w.dot(d);
  const double t = tn <= 0 ? 0.0 : (tn >= len2 ? 1.0 : tn / len2);
  const Vec3 p = b0 + t * d;
  return SegmentPoint{p, (p - a).squaredNorm(), tn > 0 && tn < len2, tn <= 0};
}

// The closest point of a convex core to vertex a, among the core's candidate
// features cand[0..nface) (faces), then nedge edges, then nvert vertices
// (global indices). rsum = r_i + r_j (m).
//  - false with *gap >= 0 set (when gap is given): a candidate face plane is at
//    height hk >= rsum, so the vertex sphere cannot touch the core; hk - rsum
//    bounds the distance from below. No candidate at all: false, gap untouched.
//  - true: *out holds the closest point, its squared distance, and the feature
//    it lies on: a face whose prism holds the vertex (its projection), else the
//    closest point of the candidate edges (an edge when strictly inside it, else
//    the end vertex) and vertices.
// *hint: the candidate face (0..nface) to try first, and where the face that
// held the vertex is written when another one does: a search hint only (for a
// convex core at most one face prism holds a point above its plane, so the
// result does not depend on it).
struct CorePoint {
  Vec3 p;             // m
  double dist2;       // m^2
  FeatureKind kind;
  int feature;        // global index of the face, edge or vertex
};
inline bool vertex_core_point(const Vec3& a, double rsum, const std::int32_t* cand, int nface,
                              int nedge, int nvert, const CoreFeatures& core, std::uint16_t* hint,
                              CorePoint* out, double* gap) {
  const std::int32_t* f = cand;
  double h[8];
  for (int k = 0; k < nface; ++k) {
    const double hk = plane_height(a, core.face[f[k]]);
    if (hk >= rsum) {
      if (gap) *gap = hk - rsum;
      return false;
    }
    if (k < 8) h[k] = hk;
  }
  auto try_face = [&](int k) {
    const int g = f[k];
    const double hk = k < 8 ? h[k] : plane_height(a, core.face[g]);
    if (!(hk > 0)) return false;
    if (!vertex_face_indexed(a, core.vertex, &core.face_vertex[core.face_start[g]], core.face_count[g],
                             core.face[g].n)
             .valid)
      return false;
    out->p = a - hk * core.face[g].n;
    out->dist2 = hk * hk;
    out->kind = FeatureKind::face;
    out->feature = g;
    return true;
  };
  const int last = *hint;
  if (last < nface && try_face(last)) return true;
  for (int k = 0; k < nface; ++k)
    if (k != last && try_face(k)) {
      *hint = static_cast<std::uint16_t>(k);
      return true;
    }
  double best = std::numeric_limits<double>::infinity();
  f += nface;
  for (int k = 0; k < nedge; ++k) {
    const EdgeWorld& e = core.edge[f[k]];
    const SegmentPoint s = vertex_segment(a, e.a0, e.d, core.edge_len2[f[k]]);
    if (s.dist2 < best) {
      best = s.dist2;
      out->p = s.p;
      if (s.interior) {
        out->kind = FeatureKind::edge;
        out->feature = f[k];
      } else {
        out->kind = FeatureKind::vertex;
        out->feature = core.edge_vertex[f[k]][s.at_start ? 0 : 1];
      }
    }
  }
  f += nedge;
  for (int k = 0; k < nvert; ++k) {
    const double d2 = (core.vertex[f[k]] - a).squaredNorm();
    if (d2 < best) {
      best = d2;
      out->p = core.vertex[f[k]];
      out->kind = FeatureKind::vertex;
      out->feature = f[k];
    }
  }
  out->dist2 = best;
  return best < std::numeric_limits<double>::infinity();
}

// Vertex-vertex pairs are counted once, from one side, and only when they are
// mutual: vertex va of core i is also the point of core i closest to vb, i.e.
// (vb - va) lies in va's normal cone, (vb - va) . (n_k - va) <= 0 for every
// neighbour n_k of va along core i's edges (a relative tolerance of 1e-9 keeps
// the borderline). Otherwise vb's own contact, with a closer point of core i,
// carries the overlap.
inline bool vertex_pair_mutual(int va, int vb, const CoreFeatures& core) {
  const Vec3 d = core.vertex[vb] - core.vertex[va];
  const double dn = d.norm();
  for (int k = core.vertex_nbr_start[va]; k < core.vertex_nbr_start[va + 1]; ++k) {
    const Vec3 e = core.vertex[core.vertex_nbr[k]] - core.vertex[va];
    if (d.dot(e) > 1e-9 * dn * e.norm()) return false;
  }
  return true;
}

// Edge-edge contact of segments A = a0 + s da and B = b0 + t db (aa = |da|^2,
// bb = |db|^2), rounded by rsum in all (m). True when the closest points of the
// two lines are strictly inside both segments, the segments are not parallel
// (kParallelTol) and the points are nearer than rsum: *pa, *pb, *dist2 set.
// Otherwise false, and *gap (when given) bounds the distance of the segments
// minus rsum from below (m): the lines' distance when they are too far apart,
// the segments' clamped distance when the closest points are not interior, or
// the points' distance. (Parallel edges are carried by vertex contacts.)
inline bool edge_edge_contact(const EdgeWorld& A, double aa, const EdgeWorld& B, double bb,
                              double rsum, Vec3* pa, Vec3* pb, double* dist2, double* gap) {
  const Vec3& a0 = A.a0;
  const Vec3& b0 = B.a0;
  const Vec3& da = A.d;
  const Vec3& db = B.d;
  const Vec3 r = b0 - a0;
  const Vec3 cr = da.cross(db);
  const double cc = cr.squaredNorm();
  // The distance of the two lines, |r . c| / |c|, bounds the segments' from
  // below: far lines cannot touch (the usual case: tested first).
  const double rc = r.dot(cr);
  if (gap) *gap = 0;
  const bool parallel = !(cc > kParallelTol * aa * bb);
  if (rc * rc >= rsum * rsum * cc) {
    if (gap && cc > 0) *gap = std::abs(rc) / std::sqrt(cc) - rsum;
    return false;
  }
  // Interior rule of edge_edge (distance.hpp), on the numerators.
  const double sn = parallel ? 0 : r.cross(db).dot(cr);
  const double tn = parallel ? 0 : r.cross(da).dot(cr);
  if (parallel || !(sn > 0 && sn < cc) || !(tn > 0 && tn < cc)) {
    if (gap) *gap = std::sqrt(segment_segment_dist2(a0, a0 + da, b0, b0 + db)) - rsum;
    return false;
  }
  *pa = a0 + (sn / cc) * da;
  *pb = b0 + (tn / cc) * db;
  const Vec3 w = *pb - *pa;
  *dist2 = w.squaredNorm();
  if (!(*dist2 < rsum * rsum)) {
    if (gap) *gap = std::sqrt(*dist2) - rsum;
    return false;
  }
  return true;
}

// The normal cone of an edge e (e2 = |e|^2) between the two faces of normals n1
// and n2 that meet at it: whether direction dir (|dir|^2 = dir2) points out of
// the core through the edge, i.e. lies between the normals seen along the
// edge. Coplanar faces make a face, not an edge: false. A relative tolerance
// keeps the borderline case of an edge lying on a face of the other core.
// Squares are compared, so no square root is taken: x >= -tol is
// x >= 0 || x^2 <= tol^2.
inline bool edge_in_cone(const Vec3& n1, const Vec3& n2, const Vec3& e, double e2, const Vec3& dir,
                         double dir2) {
  const double c12 = n1.cross(n2).dot(e);
  if (c12 * c12 <= 1e-18 * e2) return false;
  const double sgn = c12 > 0 ? 1.0 : -1.0;
  const double tol2 = 1e-12 * e2 * dir2;  // (1e-6 |e| |dir|)^2
  const double x1 = sgn * n1.cross(dir).dot(e), x2 = sgn * dir.cross(n2).dot(e);
  return (x1 >= 0 || x1 * x1 <= tol2) && (x2 >= 0 || x2 * x2 <= tol2) && dir.dot(n1 + n2) > 0;
}

// Whether an edge pair must be listed: its segments are within `cut2` (squared)
// and, for clearly non-parallel edges, the closest points of the two lines are
// inside the segments or close enough to get there. Moving either line by up to
// `margin` moves its closest-point parameter by about margin / (|d| sin angle);
// the pair is kept unless a parameter is further outside [0, 1] than 4x that.
// Nearly parallel pairs (sin angle < 0.1) are always kept.
inline bool edge_pair_may_touch(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1,
                                double cut2, double margin) {
  if (!(segment_segment_dist2(a0, a1, b0, b1) < cut2)) return false;
  const Vec3 da = a1 - a0, db = b1 - b0, r = b0 - a0;
  const Vec3 c = da.cross(db);
  const double cc = c.squaredNorm(), aa = da.squaredNorm(), bb = db.squaredNorm();
  if (cc < 0.01 * aa * bb) return true;
  const double s = r.cross(db).dot(c) / cc, t = r.cross(da).dot(c) / cc;
  const double sin_angle = std::sqrt(cc / (aa * bb));
  const double ms = 4 * margin / (std::sqrt(aa) * sin_angle);
  const double mt = 4 * margin / (std::sqrt(bb) * sin_angle);
  return s > -ms && s < 1 + ms && t > -mt && t < 1 + mt;
}

}  // namespace tube
