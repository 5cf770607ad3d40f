// Feature distance kernels between the core sub-elements of two spheropolyhedra
// (vertex = point, edge = segment, face = convex planar polygon). Pure functions:
// explicit inputs, no state. All lengths in m, in the world frame.
//
// Each kernel returns the closest points on the two CORE features; the contact
// between the swept (rounded) features exists when |pb - pa| < ra + rb, with
// normal n = (pb - pa)/|pb - pa| pointing from feature A to feature B.
//
// Interior rules (Rockable's convention): a vertex-edge or edge-edge pair only
// counts when its closest points are strictly inside the segments; otherwise a
// vertex-vertex or vertex-edge pair of lower dimension carries the contact. This
// avoids counting the same contact twice. All tolerances are relative to the
// feature sizes, never absolute, so results do not depend on the unit system:
// scaling every input by k scales every output length by k (to round-off) and
// leaves every `valid` flag unchanged. The only tolerance is kParallelTol below
// (dimensionless); every other decision is an exact sign test on a homogeneous
// expression. (Homogeneous products of up to four lengths appear, so the range
// is that of double: feature sizes between ~1e-70 and ~1e70 m.)
//
// The kernels run in the innermost loop of the engine (~1e5 calls per step), so
// they are defined inline (distance_inl.hpp): no square roots, few divisions
// (vertex_face none, vertex_edge one, edge_edge three independent reciprocals),
// interior tests done on numerators before any division, and the only
// data-dependent branch of edge_edge is the rare parallel case.
//
// Hits with valid = false still carry finite, meaningful fields (the world may
// read dist2 of any pair): see each kernel for what they hold. No kernel ever
// returns NaN or Inf for finite inputs, whatever the degeneracy (zero-length
// segments, coincident points, parallel or collinear segments, zero-area faces).
#pragma once

#include <iosfwd>

#include "core/types.hpp"

namespace tube {

struct FeatureHit {
  bool valid = false;  // the interior rule of this pair type holds
  Vec3 pa;             // closest point on feature A (m)
  Vec3 pb;             // closest point on feature B (m)
  double dist2 = 0;    // |pb - pa|^2 (m^2)
};

// Two segments with directions da, db are parallel for edge_edge when
//   |da x db|^2 <= kParallelTol |da|^2 |db|^2,   i.e. sin^2(angle) <= 1e-10,
// an angle below ~1e-5 rad. Dimensionless, so the test is scale-free. Why 1e-10:
//  - above it the interior closest points are well conditioned: their position
//    along the segments is off by ~ eps_mach |b0 - a0| / sin(angle), i.e.
//    < 1e-11 of the feature size at the threshold, and the distance itself (which
//    is stationary there) by far less;
//  - below it the contact is a line contact, which the vertex-edge pairs at the
//    ends of the overlap describe; the point-contact picture would move the
//    contact point along the whole overlap under a tiny rotation. Treating such a
//    pair as parallel changes its reported distance by at most
//    sin(angle) * overlap <= 1e-5 of the feature size.
inline constexpr double kParallelTol = 1e-10;

// Vertex-vertex: always valid.
inline FeatureHit vertex_vertex(const Vec3& a, const Vec3& b);

// Vertex a against segment [b0, b1]: valid when the projection parameter t of a
// on the segment is strictly inside (0, 1); a zero-length segment is never
// valid. When invalid, pb is the clamped closest point of the segment (so dist2
// is the point-segment distance; pb = b0 for a zero-length segment).
inline FeatureHit vertex_edge(const Vec3& a, const Vec3& b0, const Vec3& b1);

// Vertex a against a convex planar face with vertices fv[0..n-1] (CCW around the
// outward unit normal nrm). Valid when the projection of a on the face plane lies
// strictly inside the polygon and a is on the outer side (n . (a - fv[0]) > 0).
// pb is the projection. fv points to n consecutive vertex positions.
// Preconditions: n >= 3, |nrm| = 1, no two consecutive vertices equal (a
// zero-length edge has no inward side, so the face would never be valid).
// Points on the boundary or on the plane are invalid (strict rule); a zero-area
// face is never valid. When invalid, pb is still the plane projection and dist2
// the squared plane distance (not the polygon distance: see point_polygon_dist2).
inline FeatureHit vertex_face(const Vec3& a, const Vec3* fv, int n, const Vec3& nrm);
// Same, for a face given as indices into a vertex array (the layout the world uses):
// vertex k of the face is verts[idx[k]].
inline FeatureHit vertex_face_indexed(const Vec3& a, const Vec3* verts, const int* idx, int n,
                                      const Vec3& nrm);

// Segment [a0, a1] against segment [b0, b1]: valid when both closest points are
// strictly inside their segments and the segments are not parallel (relative
// tolerance on |da x db|^2 vs |da|^2 |db|^2, see kParallelTol). For parallel
// segments the vertex-edge pairs at the ends of the overlap carry the contact; the
// kernel still returns the distance (midpoint of the overlap) with valid = false.
// In detail, when invalid:
//  - not parallel: pa, pb are the clamped closest points of the two segments;
//  - parallel: the longer segment is the reference; the other one's endpoints are
//    projected on it; if the projection overlaps the reference, the point at the
//    middle of the overlap and its closest point on the other segment are
//    returned, else the nearest pair of endpoints. Zero-length segments count as
//    parallel (pa = a0, pb = b0 when both are points).
inline FeatureHit edge_edge(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);

// Clamped distances used by the neighbour list (no interior rule): the squared
// distance between the point/segment/polygon sets themselves.
inline double point_segment_dist2(const Vec3& a, const Vec3& b0, const Vec3& b1);
// Accurate to round-off for any pair of segments, parallel, degenerate or not:
// kParallelTol only selects which of two exact methods runs (the clamped
// minimisation of edge_edge, or a five-candidate minimum for nearly parallel
// and zero-length segments), the result does not depend on it.
inline double segment_segment_dist2(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);
// Projection strictly inside -> squared plane distance (either side of the
// plane), else the minimum over the polygon edges of point_segment_dist2. Same
// preconditions as vertex_face, except that zero-area faces are allowed (their
// distance is the distance to their edges).
inline double point_polygon_dist2(const Vec3& a, const Vec3* verts, const int* idx, int n,
                                  const Vec3& nrm);

// Human-readable dump (tests, logs).
std::ostream& operator<<(std::ostream& os, const FeatureHit& h);

}  // namespace tube

#include "collision/distance_inl.hpp"
