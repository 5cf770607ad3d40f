// Feature distance kernels (engine/collision/distance.hpp) against analytic
// answers, at several unit scales (the fixed-seed fuzz against brute-force dense
// sampling: collision_distance_fuzz_test.cpp).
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

}  // namespace
}  // namespace tube
