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
// feature sizes, never absolute, so results do not depend on the unit system.
#pragma once

#include "core/types.hpp"

namespace tube {

struct FeatureHit {
  bool valid = false;  // the interior rule of this pair type holds
  Vec3 pa;             // closest point on feature A (m)
  Vec3 pb;             // closest point on feature B (m)
  double dist2 = 0;    // |pb - pa|^2 (m^2)
};

// Vertex-vertex: always valid.
FeatureHit vertex_vertex(const Vec3& a, const Vec3& b);

// Vertex a against segment [b0, b1]: valid when the projection parameter t of a
// on the segment is strictly inside (0, 1).
FeatureHit vertex_edge(const Vec3& a, const Vec3& b0, const Vec3& b1);

// Vertex a against a convex planar face with vertices fv[0..n-1] (CCW around the
// outward unit normal nrm). Valid when the projection of a on the face plane lies
// strictly inside the polygon and a is on the outer side (n . (a - fv[0]) > 0).
// pb is the projection. fv points to n consecutive vertex positions.
FeatureHit vertex_face(const Vec3& a, const Vec3* fv, int n, const Vec3& nrm);
// Same, for a face given as indices into a vertex array (the layout the world uses).
FeatureHit vertex_face_indexed(const Vec3& a, const Vec3* verts, const int* idx, int n,
                               const Vec3& nrm);

// Segment [a0, a1] against segment [b0, b1]: valid when both closest points are
// strictly inside their segments and the segments are not parallel (relative
// tolerance on |da x db|^2 vs |da|^2 |db|^2). For parallel segments the
// vertex-edge pairs at the ends of the overlap carry the contact; the kernel still
// returns the distance (midpoint of the overlap) with valid = false.
FeatureHit edge_edge(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);

// Clamped distances used by the neighbour list (no interior rule): the squared
// distance between the point/segment/polygon sets themselves.
double point_segment_dist2(const Vec3& a, const Vec3& b0, const Vec3& b1);
double segment_segment_dist2(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);
double point_polygon_dist2(const Vec3& a, const Vec3* verts, const int* idx, int n,
                           const Vec3& nrm);

}  // namespace tube
