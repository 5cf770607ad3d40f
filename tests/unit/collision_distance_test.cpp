// Feature distance kernels (engine/collision/distance.hpp) against analytic
// answers, at several unit scales, plus a fixed-seed fuzz against brute-force
// dense sampling.
//
// Tolerances. Every configuration has a size L ~ 1 (times the scale k) and its
// expected answer is exact or computed in long double, so the only error is the
// round-off of a few dozen operations on O(L) numbers: ~1e-15 L. The default
// tolerance kTol = 1e-12 (relative to L, and to the distance when it is not
// small) leaves a wide margin while still catching any absolute tolerance or
// formula error. Looser tolerances are justified where they are used.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "collision/distance.hpp"

namespace tube {
namespace {

constexpr double kTol = 1e-12;

// The analytic tests run at several unit scales k (kScales below): the same
// configuration in m, in mm-sized and in km-sized units must give the same
// validity and distances scaled by k. Any tolerance fixed in m or m^2 breaks
// this at some scale.
class Scaled : public ::testing::TestWithParam<double> {
 protected:
  double k = GetParam();
  Vec3 V(double x, double y, double z) const { return k * Vec3(x, y, z); }
  Vec3 S(const Vec3& v) const { return k * v; }

  // Checks a hit against unscaled expectations (size-1 configuration).
  void expect_hit(const FeatureHit& h, bool valid, const Vec3& pa, const Vec3& pb, double dist,
                  double tol = kTol) const {
    EXPECT_EQ(h.valid, valid) << h;
    EXPECT_LE((h.pa - k * pa).norm(), tol * k) << h << "\nexpected pa " << (k * pa).transpose();
    EXPECT_LE((h.pb - k * pb).norm(), tol * k) << h << "\nexpected pb " << (k * pb).transpose();
    expect_dist(h.dist2, dist, tol);
    // dist2 is computed from local differences but must match the points.
    EXPECT_LE(std::abs(std::sqrt(h.dist2) - (h.pb - h.pa).norm()), kTol * k) << h;
  }
  void expect_dist(double dist2, double dist, double tol = kTol) const {
    ASSERT_TRUE(std::isfinite(dist2));
    EXPECT_LE(std::abs(std::sqrt(dist2) - k * dist), tol * k * std::max(1.0, dist))
        << "dist " << std::sqrt(dist2) << " expected " << k * dist;
  }
};

// 1e-3 and 1e3 are the mm and km unit systems; 1e-7 and 1e7 are extra: at 1e-7
// squared lengths are ~1e-14, so even a 1e-12 absolute threshold on |d|^2 (the
// classic bug) is caught, and at 1e7 the quartic quantities of edge_edge reach
// ~1e28 (no overflow concern either way).
const auto kScales = ::testing::Values(1.0, 1e-3, 1e3, 1e-7, 1e7);
std::string scale_name(const ::testing::TestParamInfo<double>& info) {
  const double k = info.param;
  return k == 1      ? "unit"
         : k == 1e-3 ? "milli"
         : k == 1e3  ? "kilo"
         : k < 1     ? "tenth_micro"
                     : "ten_mega";
}
INSTANTIATE_TEST_SUITE_P(Units, Scaled, kScales, scale_name);

// A fixed rotation and translation to build skewed (non-axis-aligned) cases
// from axis-aligned ones with known answers.
const Mat3& skew_rotation() {
  static const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  return R;
}
Vec3 skew(const Vec3& v) { return skew_rotation() * v + Vec3(0.3, -1.2, 2.1); }

// ---------------------------------------------------------------------------
// Vertex-vertex
// ---------------------------------------------------------------------------
TEST_P(Scaled, VertexVertex) {
  expect_hit(vertex_vertex(V(1, 2, 3), V(4, 6, 3)), true, {1, 2, 3}, {4, 6, 3}, 5);
  expect_hit(vertex_vertex(V(1, 2, 3), V(1, 2, 3)), true, {1, 2, 3}, {1, 2, 3}, 0);
}

// ---------------------------------------------------------------------------
// Vertex-edge
// ---------------------------------------------------------------------------
TEST_P(Scaled, VertexEdgeInteriorProjection) {
  const Vec3 b0 = V(0, 0, 0), b1 = V(1, 0, 0);
  expect_hit(vertex_edge(V(0.25, 0.3, 0.4), b0, b1), true, {0.25, 0.3, 0.4}, {0.25, 0, 0}, 0.5);
  // Skewed segment of length 2: a = b0 + 1.4 u + 0.3 v with v orthogonal to u.
  const Vec3 u = skew_rotation().col(0), v = skew_rotation().col(1);
  const Vec3 c0 = skew({0, 0, 0});
  const Vec3 a = c0 + 1.4 * u + 0.3 * v;
  expect_hit(vertex_edge(S(a), S(c0), S(c0 + 2 * u)), true, a, c0 + 1.4 * u, 0.3);
}

TEST_P(Scaled, VertexEdgeEndpointsAndOutsideAreInvalid) {
  const Vec3 b0 = V(0, 0, 0), b1 = V(1, 0, 0);
  // Projection exactly on an endpoint: t = 0 or 1 is not strictly inside.
  expect_hit(vertex_edge(V(0, 1, 0), b0, b1), false, {0, 1, 0}, {0, 0, 0}, 1);
  expect_hit(vertex_edge(V(1, 0, 1), b0, b1), false, {1, 0, 1}, {1, 0, 0}, 1);
  // Beyond the ends: clamped closest point.
  expect_hit(vertex_edge(V(-0.5, 1, 0), b0, b1), false, {-0.5, 1, 0}, {0, 0, 0}, std::sqrt(1.25));
  expect_hit(vertex_edge(V(1.5, 0, -2), b0, b1), false, {1.5, 0, -2}, {1, 0, 0}, std::sqrt(4.25));
}

TEST_P(Scaled, VertexEdgeOnTheLine) {
  const Vec3 b0 = V(0, 0, 0), b1 = V(1, 0, 0);
  expect_hit(vertex_edge(V(0.5, 0, 0), b0, b1), true, {0.5, 0, 0}, {0.5, 0, 0}, 0);
  expect_hit(vertex_edge(V(2, 0, 0), b0, b1), false, {2, 0, 0}, {1, 0, 0}, 1);
  expect_hit(vertex_edge(V(-3, 0, 0), b0, b1), false, {-3, 0, 0}, {0, 0, 0}, 3);
  expect_hit(vertex_edge(V(0, 0, 0), b0, b1), false, {0, 0, 0}, {0, 0, 0}, 0);  // on b0
}

TEST_P(Scaled, VertexEdgeZeroLengthEdge) {
  expect_hit(vertex_edge(V(1, 1, 1), V(1, 1, 0), V(1, 1, 0)), false, {1, 1, 1}, {1, 1, 0}, 1);
  expect_hit(vertex_edge(V(1, 1, 0), V(1, 1, 0), V(1, 1, 0)), false, {1, 1, 0}, {1, 1, 0}, 0);
}

// Just inside an endpoint by 1e-9 of the length: valid at every scale (an
// absolute threshold on t * |d|^2 would drop it at the mm scale).
TEST_P(Scaled, VertexEdgeNoAbsoluteTolerance) {
  const FeatureHit h = vertex_edge(V(1e-9, 1e-6, 0), V(0, 0, 0), V(1, 0, 0));
  expect_hit(h, true, {1e-9, 1e-6, 0}, {1e-9, 0, 0}, 1e-6);
}

// ---------------------------------------------------------------------------
// Vertex-face
// ---------------------------------------------------------------------------
class ScaledFace : public Scaled {
 protected:
  // Unit square z = 0, CCW around +z; the indexed version reads the same face
  // from a shuffled vertex array.
  std::array<Vec3, 4> sq = {V(0, 0, 0), V(1, 0, 0), V(1, 1, 0), V(0, 1, 0)};
  std::array<Vec3, 6> pool = {V(9, 9, 9), V(1, 1, 0), V(0, 0, 0),
                              V(0, 1, 0), V(1, 0, 0), V(-9, 0, 0)};
  std::array<int, 4> sq_idx = {2, 4, 1, 3};
  std::array<Vec3, 3> tri = {V(0, 0, 0), V(1, 0, 0), V(0, 1, 0)};
  const Vec3 ez{0, 0, 1};

  // Checks both kernels on the square against the expected validity; for valid
  // hits also the projection and the height.
  void square(const Vec3& a_unit, bool valid) const {
    const Vec3 pb(a_unit.x(), a_unit.y(), 0);
    const double h = std::abs(a_unit.z());
    expect_hit(vertex_face(k * a_unit, sq.data(), 4, ez), valid, a_unit, pb, h);
    expect_hit(vertex_face_indexed(k * a_unit, pool.data(), sq_idx.data(), 4, ez), valid, a_unit,
               pb, h);
    expect_dist(point_polygon_dist2(k * a_unit, pool.data(), sq_idx.data(), 4, ez),
                square_set_distance(a_unit));
  }
  static double square_set_distance(const Vec3& a) {
    const double dx = std::max({0.0, -a.x(), a.x() - 1}), dy = std::max({0.0, -a.y(), a.y() - 1});
    return std::sqrt(dx * dx + dy * dy + a.z() * a.z());
  }
};
INSTANTIATE_TEST_SUITE_P(Units, ScaledFace, kScales, scale_name);

TEST_P(ScaledFace, SquareInteriorEdgeVertexBelow) {
  square({0.3, 0.6, 0.7}, true);      // above the interior
  square({0.999, 0.001, 2.0}, true);  // above the interior, near a corner
  square({1.2, 0.5, 0.3}, false);     // above an edge region
  square({0.5, -0.2, 0.3}, false);    // above another edge region
  square({1.2, 1.3, 0.3}, false);     // above a vertex region
  square({-0.1, -0.1, 0.3}, false);   // above another vertex region
  square({0.3, 0.6, -0.7}, false);    // below the face
  square({0.3, 0.6, 0.0}, false);     // on the plane: not on the outer side
  square({2.0, 0.5, 0.0}, false);     // on the plane, outside
}

TEST_P(ScaledFace, SquareBoundaryIsNotStrictlyInside) {
  square({1.0, 0.5, 0.4}, false);  // on an edge
  square({0.5, 0.0, 0.4}, false);
  square({0.0, 0.25, 0.4}, false);
  square({0.5, 1.0, 0.4}, false);
  square({1.0, 1.0, 0.4}, false);  // on a vertex
  square({0.0, 0.0, 0.4}, false);
  // 1e-9 (relative) inside the edge: valid at every scale.
  square({1.0 - 1e-9, 0.5, 0.4}, true);
}

TEST_P(ScaledFace, Triangle) {
  auto check = [&](const Vec3& a, bool valid) {
    expect_hit(vertex_face(k * a, tri.data(), 3, ez), valid, a, {a.x(), a.y(), 0}, std::abs(a.z()));
  };
  check({0.2, 0.3, 0.5}, true);
  check({0.5, 0.5, 0.5}, false);    // exactly on the hypotenuse
  check({0.49, 0.49, 0.5}, true);   // just inside it
  check({0.6, 0.6, 0.1}, false);    // beyond the hypotenuse
  check({-0.1, -0.1, 1.0}, false);  // vertex region
  check({0.5, -0.1, 1.0}, false);   // edge region
  check({0.2, 0.3, -0.5}, false);   // below
}

// A skewed triangle and a skewed irregular convex quad: the local answer
// (projection = (x, y, 0), distance |h|) mapped by a rotation and translation.
TEST_P(ScaledFace, SkewedFaces) {
  const std::vector<std::vector<Vec3>> faces = {
      {{0, 0, 0}, {2, 0, 0}, {0.5, 1.5, 0}},
      {{0, 0, 0}, {2, 0, 0}, {2.5, 1.5, 0}, {0.5, 1, 0}},
  };
  const Vec3 nrm = skew_rotation() * ez;
  struct Q {
    double x, y, h;
    bool inside;
  };
  const std::vector<std::vector<Q>> queries = {
      {{0.8, 0.5, 0.4, true},
       {1.0, 1.2, 0.4, false},
       {-0.2, 0.1, 0.4, false},
       {0.8, 0.5, -0.4, false},
       {2.5, -0.5, 0.1, false}},
      {{1.0, 0.5, 0.3, true},
       {2.1, 0.5, 0.3, true},
       {2.4, 0.5, 0.3, false},
       {1.5, 1.4, 0.3, false},
       {1.0, 0.5, -0.3, false},
       {-1, -1, 2, false}},
  };
  for (size_t f = 0; f < faces.size(); ++f) {
    std::vector<Vec3> fv;
    std::vector<int> idx;
    for (const Vec3& v : faces[f]) {
      fv.push_back(S(skew(v)));
      idx.push_back(static_cast<int>(idx.size()));
    }
    const int n = static_cast<int>(fv.size());
    for (const Q& q : queries[f]) {
      const Vec3 a = skew({q.x, q.y, q.h}), pb = skew({q.x, q.y, 0});
      SCOPED_TRACE(testing::Message() << "face " << f << " query " << q.x << "," << q.y);
      expect_hit(vertex_face(S(a), fv.data(), n, nrm), q.inside, a, pb, std::abs(q.h));
      expect_hit(vertex_face_indexed(S(a), fv.data(), idx.data(), n, nrm), q.inside, a, pb,
                 std::abs(q.h));
      if (q.inside) expect_dist(point_polygon_dist2(S(a), fv.data(), idx.data(), n, nrm), q.h);
    }
  }
}

TEST_P(ScaledFace, PointPolygonClampedDistance) {
  // Either side of the plane, inside the projection: the plane distance.
  expect_dist(point_polygon_dist2(V(0.3, 0.6, -0.7), pool.data(), sq_idx.data(), 4, ez), 0.7);
  // Outside: distance to the nearest edge or vertex, whichever side.
  expect_dist(point_polygon_dist2(V(1.3, 0.5, -0.4), pool.data(), sq_idx.data(), 4, ez), 0.5);
  expect_dist(point_polygon_dist2(V(-0.3, 1.4, 0), pool.data(), sq_idx.data(), 4, ez), 0.5);
  expect_dist(point_polygon_dist2(V(0.5, 0.5, 0), pool.data(), sq_idx.data(), 4, ez), 0);
  // A zero-area (collinear) face is its segment.
  const std::array<Vec3, 3> line = {V(0, 0, 0), V(1, 0, 0), V(2, 0, 0)};
  const std::array<int, 3> li = {0, 1, 2};
  expect_dist(point_polygon_dist2(V(5, 0, 0), line.data(), li.data(), 3, ez), 3);
  expect_dist(point_polygon_dist2(V(1.5, 0.3, 0.4), line.data(), li.data(), 3, ez), 0.5);
  EXPECT_FALSE(vertex_face(V(1.5, 0, 0.4), line.data(), 3, ez).valid);
}

// ---------------------------------------------------------------------------
// Edge-edge
// ---------------------------------------------------------------------------
TEST_P(Scaled, EdgeEdgeCrossingSkew) {
  // A on the x axis, B in the plane z = 0.5 crossing y = 0 at x = 0.5:
  // s = 0.75 on A, t = 0.5 on B, distance 0.5 along z.
  const Vec3 a0(-1, 0, 0), a1(1, 0, 0), b0(0, -1, 0.5), b1(1, 1, 0.5);
  expect_hit(edge_edge(S(a0), S(a1), S(b0), S(b1)), true, {0.5, 0, 0}, {0.5, 0, 0.5}, 0.5);
  // Swapping A and B swaps the points.
  expect_hit(edge_edge(S(b0), S(b1), S(a0), S(a1)), true, {0.5, 0, 0.5}, {0.5, 0, 0}, 0.5);
  // Same configuration rotated and translated.
  expect_hit(edge_edge(S(skew(a0)), S(skew(a1)), S(skew(b0)), S(skew(b1))), true, skew({0.5, 0, 0}),
             skew({0.5, 0, 0.5}), 0.5);
  // Intersecting segments: distance 0, still a valid interior pair.
  expect_hit(edge_edge(S(a0), S(a1), V(0, -1, 0), V(1, 1, 0)), true, {0.5, 0, 0}, {0.5, 0, 0}, 0);
  EXPECT_LE(std::abs(segment_segment_dist2(S(a0), S(a1), S(b0), S(b1)) - k * k * 0.25),
            kTol * k * k);
}

TEST_P(Scaled, EdgeEdgeClosestAtEndpointsIsInvalid) {
  const Vec3 a0 = V(0, 0, 0), a1 = V(1, 0, 0);
  // The lines' closest point is beyond a1 (s = 1.5): clamped to a1.
  expect_hit(edge_edge(a0, a1, V(1.5, -1, 1), V(1.5, 1, 1)), false, {1, 0, 0}, {1.5, 0, 1},
             std::sqrt(1.25));
  // Lines' closest point exactly at B's endpoint (t = 1).
  expect_hit(edge_edge(a0, a1, V(0.5, -1, 1), V(0.5, 0, 1)), false, {0.5, 0, 0}, {0.5, 0, 1}, 1);
  // Lines' closest point exactly at A's endpoint (s = 0).
  expect_hit(edge_edge(a0, a1, V(0, -1, 1), V(0, 1, 1)), false, {0, 0, 0}, {0, 0, 1}, 1);
  // Both beyond: T configuration, B perpendicular to A's line, above it.
  expect_hit(edge_edge(a0, a1, V(0.5, 0, 1), V(0.5, 0, 3)), false, {0.5, 0, 0}, {0.5, 0, 1}, 1);
  // Shared endpoint.
  expect_hit(edge_edge(a0, a1, V(1, 0, 0), V(1, 1, 1)), false, {1, 0, 0}, {1, 0, 0}, 0);
}

TEST_P(Scaled, EdgeEdgeParallel) {
  const Vec3 a0 = V(0, 0, 0), a1 = V(2, 0, 0);
  // Overlapping projections: middle of the overlap [1, 2].
  expect_hit(edge_edge(a0, a1, V(1, 1, 0), V(3, 1, 0)), false, {1.5, 0, 0}, {1.5, 1, 0}, 1);
  expect_hit(edge_edge(a0, a1, V(3, 1, 0), V(1, 1, 0)), false, {1.5, 0, 0}, {1.5, 1, 0}, 1);
  // B inside A's projection (A longer), and the reverse (B longer: reference swap).
  expect_hit(edge_edge(a0, a1, V(0.5, 0, 1), V(1, 0, 1)), false, {0.75, 0, 0}, {0.75, 0, 1}, 1);
  expect_hit(edge_edge(V(0.5, 0, 1), V(1, 0, 1), a0, a1), false, {0.75, 0, 1}, {0.75, 0, 0}, 1);
  // Projections touching at one point.
  expect_hit(edge_edge(a0, a1, V(2, 1, 0), V(3, 1, 0)), false, {2, 0, 0}, {2, 1, 0}, 1);
  // Disjoint projections: nearest endpoints, whichever side and orientation.
  expect_hit(edge_edge(a0, a1, V(3, 1, 0), V(4, 1, 0)), false, {2, 0, 0}, {3, 1, 0},
             std::sqrt(2.0));
  expect_hit(edge_edge(a0, a1, V(4, 1, 0), V(3, 1, 0)), false, {2, 0, 0}, {3, 1, 0},
             std::sqrt(2.0));
  expect_hit(edge_edge(a0, a1, V(-3, 0, 1), V(-2, 0, 1)), false, {0, 0, 0}, {-2, 0, 1},
             std::sqrt(5.0));
  expect_hit(edge_edge(a1, a0, V(-2, 0, 1), V(-3, 0, 1)), false, {0, 0, 0}, {-2, 0, 1},
             std::sqrt(5.0));
  // Skewed copy of the overlapping case (parallel to round-off only).
  expect_hit(
      edge_edge(S(skew({0, 0, 0})), S(skew({2, 0, 0})), S(skew({1, 1, 0})), S(skew({3, 1, 0}))),
      false, skew({1.5, 0, 0}), skew({1.5, 1, 0}), 1);
  // The clamped set distance of the same pairs.
  expect_dist(segment_segment_dist2(a0, a1, V(1, 1, 0), V(3, 1, 0)), 1);
  expect_dist(segment_segment_dist2(a0, a1, V(3, 1, 0), V(4, 1, 0)), std::sqrt(2.0));
}

TEST_P(Scaled, EdgeEdgeCollinear) {
  const Vec3 a0 = V(0, 0, 0), a1 = V(2, 0, 0);
  expect_hit(edge_edge(a0, a1, V(1, 0, 0), V(3, 0, 0)), false, {1.5, 0, 0}, {1.5, 0, 0}, 0);
  expect_hit(edge_edge(a0, a1, V(4, 0, 0), V(3, 0, 0)), false, {2, 0, 0}, {3, 0, 0}, 1);
  expect_hit(edge_edge(a0, a1, a0, a1), false, {1, 0, 0}, {1, 0, 0}, 0);  // same segment
  expect_hit(edge_edge(a0, a1, a1, a0), false, {1, 0, 0}, {1, 0, 0}, 0);
  expect_dist(segment_segment_dist2(a0, a1, V(4, 0, 0), V(3, 0, 0)), 1);
}

TEST_P(Scaled, EdgeEdgeZeroLength) {
  const Vec3 a0 = V(0, 0, 0), a1 = V(1, 0, 0), p = V(0.5, 1, 0), q = V(3, 0, 4);
  // A point against a segment: distance to the segment, invalid, finite.
  expect_hit(edge_edge(p, p, a0, a1), false, {0.5, 1, 0}, {0.5, 0, 0}, 1);
  expect_hit(edge_edge(a0, a1, p, p), false, {0.5, 0, 0}, {0.5, 1, 0}, 1);
  expect_hit(edge_edge(a0, a1, q, q), false, {1, 0, 0}, {3, 0, 4}, std::sqrt(20.0));
  // Two points.
  expect_hit(edge_edge(p, p, q, q), false, {0.5, 1, 0}, {3, 0, 4}, std::sqrt(6.25 + 1 + 16));
  expect_hit(edge_edge(p, p, p, p), false, {0.5, 1, 0}, {0.5, 1, 0}, 0);
  expect_dist(segment_segment_dist2(p, p, a0, a1), 1);
  expect_dist(segment_segment_dist2(p, p, q, q), std::sqrt(23.25));
}

// Nearly parallel segments. Two families, with A = [0, 1] on the x axis:
//  - "over": B centred at (0.5, 0, h), turned by theta in the xy plane, so its
//    projection crosses A at its middle and the lines are h apart (along z);
//  - "beside": B = (0.3, h, 0) + u (cos, sin, 0), u in [-0.2, 0.6], coplanar with
//    A, so the segments' closest points are B's first endpoint and A.
// theta = 1e-4 is far above the parallel threshold (sin^2 = 1e-8 vs 1e-10):
// the interior points are off by ~ eps |r| / sin(theta) ~ 1e-12 along the lines
// (tolerance 1e-10 on them), while the distance is stationary there and keeps
// the default tolerance. theta = 1e-7 is parallel: the result is the middle of
// the overlap, whose distance differs from the minimum by at most
// sin(theta) * overlap (the documented bound), checked both ways.
constexpr double kOverH = 0.1;
struct NearlyParallel {
  Vec3 a0{0, 0, 0}, a1{1, 0, 0}, b0, b1;
};
NearlyParallel over(double theta) {
  const Vec3 d(0.5 * std::cos(theta), 0.5 * std::sin(theta), 0), c(0.5, 0, kOverH);
  return {{0, 0, 0}, {1, 0, 0}, c - d, c + d};
}
NearlyParallel beside(double theta) {
  const Vec3 d(std::cos(theta), std::sin(theta), 0), c(0.3, kOverH, 0);
  return {{0, 0, 0}, {1, 0, 0}, c - 0.2 * d, c + 0.6 * d};
}

TEST_P(Scaled, EdgeEdgeNearlyParallelAbove) {
  for (double theta : {1e-4, 1e-7}) {
    SCOPED_TRACE(theta);
    const NearlyParallel g = over(theta);
    const FeatureHit h = edge_edge(S(g.a0), S(g.a1), S(g.b0), S(g.b1));
    const bool valid = theta > 1e-5;
    const double point_tol = valid ? 1e-10 : std::sin(theta);
    expect_hit(h, valid, {0.5, 0, 0}, {0.5, 0, kOverH}, kOverH, point_tol);
    // The distance is the true minimum to round-off in both branches here.
    expect_dist(h.dist2, kOverH);
    expect_dist(segment_segment_dist2(S(g.a0), S(g.a1), S(g.b0), S(g.b1)), kOverH);
  }
}

TEST_P(Scaled, EdgeEdgeNearlyParallelBeside) {
  for (double theta : {1e-4, 1e-7}) {
    SCOPED_TRACE(theta);
    const NearlyParallel g = beside(theta);
    const double c = std::cos(theta), s = std::sin(theta);
    const double dmin = kOverH - 0.2 * s;  // B's first endpoint to A
    const FeatureHit h = edge_edge(S(g.a0), S(g.a1), S(g.b0), S(g.b1));
    EXPECT_FALSE(h.valid);
    if (theta > 1e-5) {
      // Not parallel: the clamped closest points, exactly.
      expect_hit(h, false, {0.3 - 0.2 * c, 0, 0}, g.b0, dmin);
    } else {
      // Parallel: A (the longer) is the reference, B projects on [0.3 - 0.2c,
      // 0.3 + 0.6c], the overlap middle is x = 0.3 + 0.2c and pb is its closest
      // point on B's line, at u = 0.2 c^2 - h s (long double for the expectation).
      const long double cl = std::cos(static_cast<long double>(theta));
      const long double sl = std::sin(static_cast<long double>(theta));
      const long double x = 0.3L + 0.2L * cl, u = 0.2L * cl * cl - kOverH * sl;
      const long double px = 0.3L + u * cl, py = kOverH + u * sl;
      const double dmid = static_cast<double>(std::sqrt((px - x) * (px - x) + py * py));
      expect_hit(h, false, {static_cast<double>(x), 0, 0},
                 {static_cast<double>(px), static_cast<double>(py), 0}, dmid);
      EXPECT_GE(dmid, dmin);
      EXPECT_LE(dmid - dmin, s * 0.8);  // sin(theta) * overlap
    }
    // The clamped set distance is the exact minimum at any angle.
    expect_dist(segment_segment_dist2(S(g.a0), S(g.a1), S(g.b0), S(g.b1)), dmin);
  }
}

// Nearly parallel segments that intersect at A's middle (B turned by theta in
// the plane of A): the set distance is 0 at any angle, while the endpoint pairs
// are sin(theta)/2 away, so a neighbour-list distance built from endpoints only
// would be off by a first-order amount. edge_edge: valid with distance 0 above
// the threshold; below it the overlap middle, within sin(theta) * overlap.
TEST_P(Scaled, EdgeEdgeNearlyParallelIntersecting) {
  for (double theta : {1e-4, 1e-7, 1e-12}) {
    SCOPED_TRACE(theta);
    const Vec3 a0(0, 0, 0), a1(1, 0, 0), m(0.5, 0, 0);
    const Vec3 d = 0.5 * Vec3(std::cos(theta), std::sin(theta), 0);
    const FeatureHit h = edge_edge(S(a0), S(a1), S(m - d), S(m + d));
    expect_dist(segment_segment_dist2(S(a0), S(a1), S(m - d), S(m + d)), 0);
    if (theta > 1e-5) {
      expect_hit(h, true, m, m, 0, 1e-10);
    } else {
      EXPECT_FALSE(h.valid);
      EXPECT_LE(std::sqrt(h.dist2), k * std::sin(theta));
    }
  }
}

// Validity switches at sin^2(theta) = kParallelTol (theta ~ 1e-5): 1% either side
// of it is far outside the round-off of |da x db|^2 (relative ~ eps / theta ~
// 1e-11, computed from the cross product).
TEST_P(Scaled, EdgeEdgeParallelThreshold) {
  const double theta_c = std::asin(std::sqrt(kParallelTol));
  for (double f : {0.5, 0.99, 1.01, 2.0}) {
    const double theta = f * theta_c;
    SCOPED_TRACE(theta);
    const NearlyParallel g = over(theta);
    const FeatureHit h = edge_edge(S(g.a0), S(g.a1), S(g.b0), S(g.b1));
    EXPECT_EQ(h.valid, f > 1);
    expect_dist(h.dist2, kOverH);
  }
}

// ---------------------------------------------------------------------------
// Scale invariance of random configurations: same validity at k = 1e-3, 1e3
// (and 1e-7, 1e7) as at k = 1, and distances and points scaled by k to
// round-off. (The analytic tests above also run at all these scales.) The
// configurations are general or exactly degenerate in a way that survives
// scaling (zero length, shared endpoints, axis-aligned parallels);
// configurations within round-off of a validity boundary are ambiguous by
// nature and excluded here (the exact boundaries are tested above).
// ---------------------------------------------------------------------------
TEST(CollisionDistance, ScaleInvarianceRandom) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> U(-1, 1);
  auto rv = [&] { return Vec3(U(rng), U(rng), U(rng)); };
  const Mat3& R = skew_rotation();
  const std::array<Vec3, 4> quad_local = {Vec3(-0.6, -0.5, 0), Vec3(0.7, -0.4, 0),
                                          Vec3(0.5, 0.6, 0), Vec3(-0.4, 0.5, 0)};
  std::array<Vec3, 4> quad;
  for (int i = 0; i < 4; ++i) quad[i] = R * quad_local[i];
  const std::array<int, 4> qi = {0, 1, 2, 3};
  const Vec3 nrm = R.col(2);
  int valid_seen[3] = {0, 0, 0};
  for (int it = 0; it < 3000; ++it) {
    Vec3 a0 = rv(), a1 = rv(), b0 = rv(), b1 = rv();
    switch (it % 6) {
      case 1:  // zero-length B
        b1 = b0;
        break;
      case 2:  // shared endpoint
        b0 = a1;
        break;
      case 3:  // parallel
        a1 = a0 + Vec3(U(rng), 0, 0), b1 = b0 + Vec3(U(rng), 0, 0);
        break;
      case 4:  // coplanar
        a0.z() = a1.z() = b0.z() = b1.z() = 0;
        break;
      default:
        break;
    }
    const FeatureHit e1 = edge_edge(a0, a1, b0, b1), v1 = vertex_edge(a0, b0, b1);
    const FeatureHit f1 = vertex_face(a0, quad.data(), 4, nrm);
    const double s1 = segment_segment_dist2(a0, a1, b0, b1);
    const double p1 = point_polygon_dist2(a0, quad.data(), qi.data(), 4, nrm);
    valid_seen[0] += e1.valid, valid_seen[1] += v1.valid, valid_seen[2] += f1.valid;
    for (double k : {1e-3, 1e3, 1e-7, 1e7}) {
      std::array<Vec3, 4> qk;
      for (int i = 0; i < 4; ++i) qk[i] = k * quad[i];
      auto same = [&](const FeatureHit& h1, const FeatureHit& hk, const char* what) {
        EXPECT_EQ(h1.valid, hk.valid) << what << " it " << it << " k " << k;
        EXPECT_LE((hk.pa / k - h1.pa).norm(), kTol) << what << " it " << it;
        EXPECT_LE((hk.pb / k - h1.pb).norm(), kTol) << what << " it " << it;
        EXPECT_LE(std::abs(std::sqrt(hk.dist2) / k - std::sqrt(h1.dist2)), kTol) << what;
      };
      same(e1, edge_edge(k * a0, k * a1, k * b0, k * b1), "edge_edge");
      same(v1, vertex_edge(k * a0, k * b0, k * b1), "vertex_edge");
      same(f1, vertex_face(k * a0, qk.data(), 4, nrm), "vertex_face");
      same(vertex_vertex(a0, b0), vertex_vertex(k * a0, k * b0), "vertex_vertex");
      EXPECT_LE(std::abs(std::sqrt(segment_segment_dist2(k * a0, k * a1, k * b0, k * b1)) / k -
                         std::sqrt(s1)),
                kTol);
      EXPECT_LE(std::abs(std::sqrt(point_polygon_dist2(k * a0, qk.data(), qi.data(), 4, nrm)) / k -
                         std::sqrt(p1)),
                kTol);
    }
  }
  // The sample exercises both outcomes of every interior rule.
  for (int v : valid_seen) {
    EXPECT_GT(v, 100);
    EXPECT_LT(v, 2900);
  }
}

// ---------------------------------------------------------------------------
// Fuzz against brute-force dense sampling, with degenerate configurations.
// ---------------------------------------------------------------------------
bool finite(const FeatureHit& h) {
  return h.pa.allFinite() && h.pb.allFinite() && std::isfinite(h.dist2);
}

// Minimum distance between N x N samples (endpoints included) of two segments.
// The true minimum is attained at some (s*, t*); the nearest sample pair is at
// most half a sample step away on each, so
//   sampled - (|da| + |db|) / (2 (N - 1)) <= true minimum <= sampled.
constexpr int kSegSamples = 201;
double sampled_segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < kSegSamples; ++i) {
    const Vec3 p = a0 + (a1 - a0) * (double(i) / (kSegSamples - 1));
    for (int j = 0; j < kSegSamples; ++j) {
      const Vec3 q = b0 + (b1 - b0) * (double(j) / (kSegSamples - 1));
      best = std::min(best, (q - p).squaredNorm());
    }
  }
  return std::sqrt(best);
}
double sampled_point_segment(const Vec3& a, const Vec3& b0, const Vec3& b1) {
  double best = std::numeric_limits<double>::infinity();
  for (int j = 0; j < kSegSamples; ++j) {
    const Vec3 q = b0 + (b1 - b0) * (double(j) / (kSegSamples - 1));
    best = std::min(best, (q - a).squaredNorm());
  }
  return std::sqrt(best);
}

// Random segment pairs, one degenerate family per residue of `it`.
struct SegPair {
  Vec3 a0, a1, b0, b1;
};
SegPair random_pair(std::mt19937_64& rng, int it) {
  std::uniform_real_distribution<double> U(-1, 1), E(-6, 6), T(-9, -3);
  auto rv = [&] { return Vec3(U(rng), U(rng), U(rng)); };
  const double scale = std::pow(10.0, E(rng));  // mm features and km features alike
  SegPair g{rv(), rv(), rv(), rv()};
  const Vec3 da = g.a1 - g.a0;
  switch (it % 12) {
    case 1:  // zero-length B
      g.b1 = g.b0;
      break;
    case 2:  // two points
      g.a1 = g.a0, g.b1 = g.b0;
      break;
    case 3:  // point on B's endpoint
      g.a1 = g.a0;
      g.b0 = g.a0;
      break;
    case 4:  // exactly parallel (to round-off)
      g.b1 = g.b0 + U(rng) * 2 * da;
      break;
    case 5:  // collinear, overlapping or not
      g.b0 = g.a0 + 1.5 * U(rng) * da, g.b1 = g.a0 + 1.5 * U(rng) * da;
      break;
    case 6: {  // nearly parallel, 1e-9 .. 1e-3 rad, close together
      const Vec3 axis = da.unitOrthogonal();
      const Mat3 Rt = Eigen::AngleAxisd(std::pow(10.0, T(rng)), axis).toRotationMatrix();
      g.b0 = g.a0 + 0.3 * U(rng) * da + 0.1 * rv();
      g.b1 = g.b0 + U(rng) * 2 * (Rt * da);
      break;
    }
    case 7:  // shared endpoint
      g.b0 = g.a1;
      break;
    case 8:  // same segment reversed
      g.b0 = g.a1, g.b1 = g.a0;
      break;
    case 9: {  // B through a point of A
      const Vec3 p = g.a0 + 0.5 * (1 + U(rng)) * da, v = rv();
      g.b0 = p + v, g.b1 = p - 0.5 * (1 + U(rng)) * v;
      break;
    }
    case 10:  // B's endpoint on A
      g.b0 = g.a0 + 0.5 * (1 + U(rng)) * da;
      break;
    default:
      break;
  }
  g.a0 *= scale, g.a1 *= scale, g.b0 *= scale, g.b1 *= scale;
  return g;
}

TEST(CollisionDistance, FuzzSegmentsAgainstSampling) {
  std::mt19937_64 rng(0x7ab5e11);
  int parallel = 0, valid = 0;
  for (int it = 0; it < 3000; ++it) {
    const SegPair g = random_pair(rng, it);
    SCOPED_TRACE(testing::Message() << "it " << it);
    const Vec3 da = g.a1 - g.a0, db = g.b1 - g.b0;
    const double la = da.norm(), lb = db.norm();
    const double size = std::max({la, lb, (g.b0 - g.a0).norm(), (g.b1 - g.a0).norm()});
    const double tol = 1e-12 * size;
    const double sampled = sampled_segment_distance(g.a0, g.a1, g.b0, g.b1);
    const double samp_err = (la + lb) / (2.0 * (kSegSamples - 1));

    // Clamped set distance: the true minimum.
    const double dss = std::sqrt(segment_segment_dist2(g.a0, g.a1, g.b0, g.b1));
    ASSERT_TRUE(std::isfinite(dss));
    EXPECT_LE(dss, sampled + tol);
    EXPECT_GE(dss, sampled - samp_err - tol);

    const FeatureHit h = edge_edge(g.a0, g.a1, g.b0, g.b1);
    ASSERT_TRUE(finite(h)) << h;
    // The points are on their segments and dist2 is their distance.
    EXPECT_LE(std::sqrt(point_segment_dist2(h.pa, g.a0, g.a1)), tol) << h;
    EXPECT_LE(std::sqrt(point_segment_dist2(h.pb, g.b0, g.b1)), tol) << h;
    EXPECT_LE(std::abs(std::sqrt(h.dist2) - (h.pb - h.pa).norm()), tol) << h;
    const double dee = std::sqrt(h.dist2);
    // Parallel per the documented test, and the exact-arithmetic reference
    // (long double) of the interior parameters for the validity check.
    const double sin_angle = la > 0 && lb > 0 ? da.cross(db).norm() / (la * lb) : 0.0;
    const bool is_parallel = da.cross(db).squaredNorm() <= kParallelTol * la * la * lb * lb;
    parallel += is_parallel, valid += h.valid;
    if (is_parallel) {
      EXPECT_FALSE(h.valid);
      // The overlap midpoint: never below the minimum, at most sin(angle) times
      // the segment lengths above it (plus sampling error on the lower side).
      EXPECT_GE(dee, sampled - samp_err - tol);
      EXPECT_LE(dee, sampled + sin_angle * (la + lb) + tol);
    } else {
      EXPECT_LE(dee, sampled + tol);
      EXPECT_GE(dee, sampled - samp_err - tol);
      EXPECT_LE(std::abs(dee - dss), tol);
      using L = long double;
      const Eigen::Matrix<L, 3, 1> A = da.cast<L>(), B = db.cast<L>(), r = (g.b0 - g.a0).cast<L>();
      const auto c = A.cross(B);
      const L cc = c.squaredNorm();
      const L s = r.cross(B).dot(c) / cc, t = r.cross(A).dot(c) / cc;
      const L m = 1e-9L;
      if (h.valid) {
        EXPECT_TRUE(s > -m && s < 1 + m && t > -m && t < 1 + m) << s << " " << t;
      }
      if (s > m && s < 1 - m && t > m && t < 1 - m) {
        EXPECT_TRUE(h.valid) << s << " " << t;
      }
      if (s < -m || s > 1 + m || t < -m || t > 1 + m) {
        EXPECT_FALSE(h.valid) << s << " " << t;
      }
    }

    // Vertex-edge and point-segment with a0 as the vertex.
    const FeatureHit ve = vertex_edge(g.a0, g.b0, g.b1);
    ASSERT_TRUE(finite(ve)) << ve;
    const double sp = sampled_point_segment(g.a0, g.b0, g.b1);
    const double dve = std::sqrt(ve.dist2);
    EXPECT_LE(dve, sp + tol);
    EXPECT_GE(dve, sp - lb / (2.0 * (kSegSamples - 1)) - tol);
    EXPECT_LE(std::abs(dve - std::sqrt(point_segment_dist2(g.a0, g.b0, g.b1))), tol);
    if (lb == 0) {
      EXPECT_FALSE(ve.valid);
    } else {  // validity against the long double projection parameter
      using L = long double;
      const L t = (g.a0 - g.b0).cast<L>().dot(db.cast<L>()) / db.cast<L>().squaredNorm();
      if (t > 1e-9L && t < 1 - 1e-9L) {
        EXPECT_TRUE(ve.valid) << t;
      }
      if (t < -1e-9L || t > 1 + 1e-9L) {
        EXPECT_FALSE(ve.valid) << t;
      }
    }
  }
  // Each family was exercised.
  EXPECT_GT(parallel, 500);
  EXPECT_GT(valid, 200);
}

// Random convex polygons (points of an ellipse in angular order, CCW around the
// local z), rotated and translated, including zero-area and sliver faces, with
// query points in general position, on the plane, above vertices and edges.
TEST(CollisionDistance, FuzzPolygonsAgainstSampling) {
  std::mt19937_64 rng(0xfacade);
  std::uniform_real_distribution<double> U(-1, 1), P(0, 1), E(-6, 6);
  int valid = 0, invalid = 0;
  for (int it = 0; it < 2000; ++it) {
    SCOPED_TRACE(testing::Message() << "it " << it);
    const int n = 3 + it % 4;
    const double scale = std::pow(10.0, E(rng));
    double ax = 0.5 + P(rng), ay = 0.5 + P(rng);
    const int family = (it / 4) % 6;
    if (family == 1) ay = 0;      // zero area: all vertices on a line
    if (family == 2) ay *= 1e-8;  // sliver
    std::vector<double> ang(n);
    for (double& x : ang) x = 2 * std::numbers::pi * P(rng);
    std::sort(ang.begin(), ang.end());
    std::vector<Vec3> local(n);
    for (int i = 0; i < n; ++i) local[i] = Vec3(ax * std::cos(ang[i]), ay * std::sin(ang[i]), 0);
    Vec3 q(1.5 * U(rng), 1.5 * U(rng), U(rng));
    if (family == 3) q.z() = 0;                                            // on the plane
    if (family == 4) q.head<2>() = local[it % n].head<2>();                // above a vertex
    if (family == 5) q.head<2>() = 0.5 * (local[0] + local[1]).head<2>();  // above an edge
    const Mat3 R =
        Eigen::AngleAxisd(std::numbers::pi * U(rng), Vec3(U(rng), U(rng), U(rng)).normalized())
            .toRotationMatrix();
    const Vec3 shift = 0.5 * Vec3(U(rng), U(rng), U(rng));
    std::vector<Vec3> fv(n);
    std::vector<int> idx(n);
    for (int i = 0; i < n; ++i) fv[i] = scale * (R * local[i] + shift), idx[i] = n - 1 - i;
    std::vector<Vec3> pool(fv.rbegin(), fv.rend());  // indexed through idx
    const Vec3 a = scale * (R * q + shift), nrm = R.col(2);
    double size = 0;
    for (const Vec3& v : fv) size = std::max(size, (v - a).norm());
    const double tol = 1e-12 * size;

    // Brute force: triangle fan, barycentric grid of M steps. Any point of a
    // triangle is within (longest edge) / M of a grid node.
    constexpr int M = 64;
    double best = std::numeric_limits<double>::infinity(), longest = 0;
    for (int t = 1; t + 1 < n; ++t) {
      const Vec3 &p0 = fv[0], &p1 = fv[t], &p2 = fv[t + 1];
      longest = std::max({longest, (p1 - p0).norm(), (p2 - p1).norm(), (p0 - p2).norm()});
      for (int i = 0; i <= M; ++i)
        for (int j = 0; i + j <= M; ++j) {
          const Vec3 p = p0 + (p1 - p0) * (double(i) / M) + (p2 - p0) * (double(j) / M);
          best = std::min(best, (p - a).squaredNorm());
        }
    }
    const double sampled = std::sqrt(best), samp_err = longest / M;

    const double dpp = std::sqrt(point_polygon_dist2(a, pool.data(), idx.data(), n, nrm));
    ASSERT_TRUE(std::isfinite(dpp));
    EXPECT_LE(dpp, sampled + tol);
    EXPECT_GE(dpp, sampled - samp_err - tol);

    const FeatureHit h = vertex_face(a, fv.data(), n, nrm);
    const FeatureHit hi = vertex_face_indexed(a, pool.data(), idx.data(), n, nrm);
    ASSERT_TRUE(finite(h)) << h;
    EXPECT_EQ(h.valid, hi.valid);
    EXPECT_EQ(h.dist2, hi.dist2);
    valid += h.valid, invalid += !h.valid;
    if (h.valid) {  // the plane distance is then the polygon distance
      EXPECT_LE(std::abs(std::sqrt(h.dist2) - dpp), tol);
      EXPECT_GT(nrm.dot(a - fv[0]), 0);
    }
    if (family == 1) {  // zero area: no strict interior
      EXPECT_FALSE(h.valid);
    }
    // Validity against the local description, away from round-off of the
    // boundaries (margin 1e-9 of the size): strictly inside iff the query is on
    // the left of every CCW edge in the local plane.
    const double m = 1e-9 * (1 + std::abs(q.z()) + 2);
    bool in = q.z() > m, out = q.z() < -m;
    for (int i = 0; i < n; ++i) {
      const Vec3 &p = local[i], &r = local[(i + 1) % n];
      const Vec3 e = r - p;
      const double side = (e.x() * (q.y() - p.y()) - e.y() * (q.x() - p.x())) / e.norm();
      in = in && side > m;
      out = out || side < -m;
    }
    if (in) {
      EXPECT_TRUE(h.valid);
    }
    if (out) {
      EXPECT_FALSE(h.valid);
    }
  }
  EXPECT_GT(valid, 100);
  EXPECT_GT(invalid, 100);
}

}  // namespace
}  // namespace tube
