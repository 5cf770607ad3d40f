// Feature distance kernels (engine/collision/distance.hpp) against brute-force
// dense sampling: a fixed-seed fuzz of random segments and polygons (the
// analytic cases at several unit scales: collision_distance_test.cpp).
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
