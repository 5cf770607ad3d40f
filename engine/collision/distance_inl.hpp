// Inline definitions of the feature distance kernels declared in distance.hpp.
// Included from distance.hpp only.
//
// Conventions used throughout:
//  - Every decision is a sign test on a homogeneous polynomial of the input
//    coordinate differences (or a ratio test against kParallelTol), so it is
//    invariant under a change of unit. Interior tests compare numerators with
//    denominators (0 < tn < |d|^2) instead of dividing first: cheaper, and no
//    division by zero is ever evaluated for a degenerate feature.
//  - Distances are computed from local difference vectors (b0 - a0, da, db, ...)
//    rather than from the returned world points, which keeps their accuracy
//    relative to the feature size even far from the origin.
#pragma once

#include <cassert>

namespace tube {
namespace detail {

inline double clamp01(double x) { return x < 0 ? 0.0 : (x > 1 ? 1.0 : x); }

// Parameter t in [0, 1] of the point of segment [b0, b0 + d] closest to a point p,
// from w = p - b0 and len2 = |d|^2. A zero-length segment gives t = 0 (tn = 0
// takes the first branch), so no 0/0 is ever produced.
inline double clamped_param(const Vec3& w, const Vec3& d, double len2) {
  const double tn = w.dot(d);
  return tn <= 0 ? 0.0 : (tn >= len2 ? 1.0 : tn / len2);
}

// True when the projection of a on the plane of the polygon (vertices vert(k),
// CCW around the unit normal nrm) is strictly inside it, i.e. a is strictly on
// the inner side of every edge's side plane. For the edge e = v_k+1 - v_k the
// inward side normal is nrm x e, and with w_k = a - v_k
//   (nrm x e) . w_k = nrm . (e x w_k) = nrm . (w_k x w_k+1),
// a triple product of consecutive vertex-to-point vectors: no projection, no
// normalisation, and 3 fewer operations per edge than forming e. (Its round-off
// grows with the height of a above the face, ~ eps |w|^2, which only matters
// for points within ~eps height of an edge plane, i.e. on the boundary anyway.)
// A zero-area polygon has no strict interior (its edges point both ways along
// the line), so it is never inside. The loop does not exit early: the result is
// accumulated with &, so the body is branch-free and n is the only trip count
// (n is 3 or 4 in practice, where an early exit saves little and mispredicts).
template <class VertexAt>
inline bool projects_inside(const Vec3& a, const Vec3& w0, int n, const Vec3& nrm, VertexAt vert) {
  bool inside = n >= 3;
  Vec3 wk = w0;
  for (int k = 1; k < n; ++k) {
    const Vec3 wn = a - vert(k);
    inside &= nrm.dot(wk.cross(wn)) > 0;
    wk = wn;
  }
  inside &= nrm.dot(wk.cross(w0)) > 0;
  return inside;
}

// Shared body of vertex_face and vertex_face_indexed; vert(k) returns vertex k.
template <class VertexAt>
inline FeatureHit vertex_face_impl(const Vec3& a, int n, const Vec3& nrm, VertexAt vert) {
  assert(n >= 3);
  const Vec3 w0 = a - vert(0);
  const double h = nrm.dot(w0);  // signed height above the plane
  FeatureHit hit;
  hit.valid = (h > 0) & projects_inside(a, w0, n, nrm, vert);
  hit.pa = a;
  hit.pb = a - h * nrm;
  hit.dist2 = h * h;
  return hit;
}

// Closest parameters s (on A = [a0, a0 + da]) and t (on B = [b0, b0 + db]) and
// the squared distance; r = b0 - a0 throughout, so the separation is
//   w(s, t) = pb - pa = r + t db - s da.
struct SegParams {
  double s, t, d2;
};
inline double separation2(const Vec3& r, const Vec3& da, const Vec3& db, double s, double t) {
  return (r + t * db - s * da).squaredNorm();
}

// Non-parallel segments (Ericson, Real-Time Collision Detection 5.1.9, made
// branch-free): given the unconstrained minimiser s* of the lines,
//   s0 = clamp(s*),  t = clamp(t_opt(s0)),  s = clamp(s_opt(t)).
// Why it is exact: |w|^2 is a strictly convex quadratic in (s, t). Minimising
// over t in R first leaves a convex function of s with minimiser s*, so
// (s0, t_opt(s0)) minimises over [0,1] x R; hence the minimum over t in [0, 1]
// of the partial minimum over s in [0, 1] is at clamp(t_opt(s0)) (convexity),
// and the last step is the best s for that t. When t_opt(s0) was not clamped,
// the last step returns s0 again (unique minimiser), so no branch is needed.
// sn = s* |c|^2 with c = da x db, cc = |c|^2 > 0 and aa, bb > 0 (implied).
// Written on the scalar products ab = da.db, ra = r.da, rb = r.db, with the
// three reciprocals formed up front: they are independent, so the dependent
// chain s0 -> t -> s is a few multiplies instead of three serial divisions
// (the kernel is latency-bound: ~1.5x faster than with the divisions in line).
inline SegParams nonparallel_params(const Vec3& r, const Vec3& da, double aa, const Vec3& db,
                                    double bb, double sn, double cc) {
  const double icc = 1.0 / cc, iaa = 1.0 / aa, ibb = 1.0 / bb;
  const double ab = da.dot(db), ra = r.dot(da), rb = r.dot(db);
  const double s0 = clamp01(sn * icc);
  const double t = clamp01((s0 * ab - rb) * ibb);  // t_opt(s0): (a0 + s0 da - b0).db / bb
  const double s = clamp01((ra + t * ab) * iaa);   // s_opt(t): (b0 + t db - a0).da / aa
  return SegParams{s, t, separation2(r, da, db, s, t)};
}

// Parallel (or degenerate) segments: reference segment R = [r0, r0 + dr] (the
// longer one, rr = |dr|^2) and the other one O = [o0, o0 + dd] (oo = |dd|^2),
// rel = o0 - r0. Returns s on R and t on O: the middle of the overlap of O's
// projection on R, or the nearest endpoints when the projections do not overlap.
inline SegParams parallel_params(const Vec3& rel, const Vec3& dr, double rr, const Vec3& dd,
                                 double oo) {
  if (rr == 0) return SegParams{0.0, 0.0, rel.squaredNorm()};  // two points
  // Projections of O's endpoints on R, in units of rr (parameter * rr).
  const double u0 = rel.dot(dr), u1 = (rel + dd).dot(dr);
  const double umin = u0 < u1 ? u0 : u1, umax = u0 < u1 ? u1 : u0;
  const double lo = umin > 0 ? umin : 0.0, hi = umax < rr ? umax : rr;
  double s, t;
  if (lo <= hi) {
    s = 0.5 * (lo + hi) / rr;
    t = clamped_param(s * dr - rel, dd, oo);  // closest point of O to R(s)
  } else if (umax < 0) {                      // O entirely before r0: r0 and O's last endpoint
    s = 0.0;
    t = u0 < u1 ? 1.0 : 0.0;
  } else {  // O entirely beyond r1: r1 and O's first endpoint
    s = 1.0;
    t = u0 < u1 ? 0.0 : 1.0;
  }
  return SegParams{s, t, separation2(rel, dr, dd, s, t)};
}

// Squared distance of nearly parallel or degenerate segments, exact for any
// angle (used by segment_segment_dist2 below the parallel threshold, where the
// line-line parameter s* is ill-conditioned). The minimum over the parameter
// square is either interior or on one of its sides s = 0, s = 1, t = 0, t = 1,
// i.e. an endpoint-to-segment distance: the best of the four endpoint
// candidates is exact on the boundary. The interior candidate is the
// (possibly inaccurate) s* with t re-derived from it: a pair of points of the
// segments, so it never undercuts the true minimum, and the separation is
// orthogonal to db, so an error in s* only moves the points along the valley
// where the distance varies at rate sin(angle): second order. The minimum of
// the five is the distance to round-off whatever the angle.
inline double degenerate_dist2(const Vec3& r, const Vec3& da, double aa, const Vec3& db, double bb,
                               double sn, double cc) {
  // a0 and a1 against B; b0 and b1 against A.
  double d2 = separation2(r, da, db, 0.0, clamped_param(-r, db, bb));
  double dk = separation2(r, da, db, 1.0, clamped_param(da - r, db, bb));
  d2 = dk < d2 ? dk : d2;
  dk = separation2(r, da, db, clamped_param(r, da, aa), 0.0);
  d2 = dk < d2 ? dk : d2;
  dk = separation2(r, da, db, clamped_param(r + db, da, aa), 1.0);
  d2 = dk < d2 ? dk : d2;
  if (cc > 0 && sn > 0 && sn < cc) {
    const double s = sn / cc;
    dk = separation2(r, da, db, s, clamped_param(s * da - r, db, bb));
    d2 = dk < d2 ? dk : d2;
  }
  return d2;
}

}  // namespace detail

inline FeatureHit vertex_vertex(const Vec3& a, const Vec3& b) {
  FeatureHit hit;
  hit.valid = true;
  hit.pa = a;
  hit.pb = b;
  hit.dist2 = (b - a).squaredNorm();
  return hit;
}

inline FeatureHit vertex_edge(const Vec3& a, const Vec3& b0, const Vec3& b1) {
  const Vec3 d = b1 - b0, w = a - b0;
  const double tn = w.dot(d), len2 = d.squaredNorm();
  // 0 < tn < len2 is never true for len2 = 0, so a zero-length edge is invalid.
  const double t = tn <= 0 ? 0.0 : (tn >= len2 ? 1.0 : tn / len2);
  FeatureHit hit;
  hit.valid = (tn > 0) & (tn < len2);
  hit.pa = a;
  hit.pb = b0 + t * d;
  hit.dist2 = (t * d - w).squaredNorm();
  return hit;
}

inline FeatureHit vertex_face(const Vec3& a, const Vec3* fv, int n, const Vec3& nrm) {
  return detail::vertex_face_impl(a, n, nrm, [fv](int k) -> const Vec3& { return fv[k]; });
}

inline FeatureHit vertex_face_indexed(const Vec3& a, const Vec3* verts, const int* idx, int n,
                                      const Vec3& nrm) {
  return detail::vertex_face_impl(a, n, nrm,
                                  [verts, idx](int k) -> const Vec3& { return verts[idx[k]]; });
}

inline FeatureHit edge_edge(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  const Vec3 da = a1 - a0, db = b1 - b0, r = b0 - a0;
  const double aa = da.squaredNorm(), bb = db.squaredNorm();
  // |da x db|^2 from the cross product itself, not from the Lagrange identity
  // aa bb - (da.db)^2: the latter cancels catastrophically for nearly parallel
  // segments (relative error ~ eps_mach / angle^2, i.e. 1e-6 at the threshold).
  const Vec3 c = da.cross(db);
  const double cc = c.squaredNorm();
  FeatureHit hit;
  detail::SegParams p;
  if (cc > kParallelTol * aa * bb) [[likely]] {
    // Closest points of the two lines: pa = a0 + s* da, pb = b0 + t* db with
    //   s* = ((b0 - a0) x db) . c / |c|^2,   t* = ((b0 - a0) x da) . c / |c|^2,
    // whose error along the lines is ~ eps_mach |r| / sin(angle) (vs / sin^2 for
    // the usual normal-equation form). Interior rule on the numerators; the
    // points come from the clamped minimisation, which returns (s*, t*) itself
    // (to round-off) when the pair is valid.
    const double sn = r.cross(db).dot(c), tn = r.cross(da).dot(c);
    hit.valid = (sn > 0) & (sn < cc) & (tn > 0) & (tn < cc);
    p = detail::nonparallel_params(r, da, aa, db, bb, sn, cc);
  } else if (aa >= bb) {
    p = detail::parallel_params(r, da, aa, db, bb);
  } else {  // B is the reference: swap the roles, then the parameters back
    const detail::SegParams q = detail::parallel_params(-r, db, bb, da, aa);
    p = detail::SegParams{q.t, q.s, q.d2};
  }
  hit.pa = a0 + p.s * da;
  hit.pb = b0 + p.t * db;
  hit.dist2 = p.d2;
  return hit;
}

inline double point_segment_dist2(const Vec3& a, const Vec3& b0, const Vec3& b1) {
  const Vec3 d = b1 - b0, w = a - b0;
  const double t = detail::clamped_param(w, d, d.squaredNorm());
  return (t * d - w).squaredNorm();
}

inline double segment_segment_dist2(const Vec3& a0, const Vec3& a1, const Vec3& b0,
                                    const Vec3& b1) {
  const Vec3 da = a1 - a0, db = b1 - b0, r = b0 - a0;
  const double aa = da.squaredNorm(), bb = db.squaredNorm();
  const Vec3 c = da.cross(db);
  const double cc = c.squaredNorm(), sn = r.cross(db).dot(c);
  // Well-conditioned angle: the clamped minimisation of edge_edge (exact). Below
  // the threshold its starting point s* degrades as eps / sin(angle), so the
  // rare nearly parallel and degenerate pairs take the five-candidate minimum,
  // exact for any angle. The threshold only selects the cheaper exact method:
  // the result does not depend on it.
  if (cc > kParallelTol * aa * bb) [[likely]] {
    return detail::nonparallel_params(r, da, aa, db, bb, sn, cc).d2;
  }
  return detail::degenerate_dist2(r, da, aa, db, bb, sn, cc);
}

inline double point_polygon_dist2(const Vec3& a, const Vec3* verts, const int* idx, int n,
                                  const Vec3& nrm) {
  auto vert = [verts, idx](int k) -> const Vec3& { return verts[idx[k]]; };
  const Vec3 w0 = a - vert(0);
  if (detail::projects_inside(a, w0, n, nrm, vert)) {
    const double h = nrm.dot(w0);
    return h * h;
  }
  // Outside (or on the boundary, or a zero-area face): the closest point is on
  // the boundary.
  double d2 = point_segment_dist2(a, vert(n - 1), vert(0));
  for (int k = 1; k < n; ++k) {
    const double dk = point_segment_dist2(a, vert(k - 1), vert(k));
    d2 = dk < d2 ? dk : d2;
  }
  return d2;
}

}  // namespace tube
