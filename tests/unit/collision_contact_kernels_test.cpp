// The narrow phase's contact kernels (engine/collision/contact_kernels.hpp), the
// ones the world's force loop runs, against the reference kernels of
// distance.hpp (same interior rules, same closest points to round-off) and
// brute force (the closest point of a box core), at several unit scales.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "collision/contact_kernels.hpp"

namespace tube {
namespace {

constexpr double kScales[] = {1e-3, 1.0, 1e3};

// A box core of half sizes hx, hy, hz about the origin (8 vertices, 12 edges,
// 6 faces counter-clockwise seen from outside), as the world lays it out.
struct BoxCore {
  std::vector<Vec3> v;
  std::vector<std::array<int, 2>> edge_v;
  std::vector<EdgeWorld> e;
  std::vector<double> e2;
  std::vector<FaceWorld> f;
  std::vector<int> fstart, fcount, fidx;
  std::vector<int> nbr_start{0}, nbr;
  CoreFeatures view() const {
    CoreFeatures c;
    c.vertex = v.data();
    c.edge = e.data();
    c.edge_len2 = e2.data();
    c.edge_vertex = edge_v.data();
    c.face = f.data();
    c.face_start = fstart.data();
    c.face_count = fcount.data();
    c.face_vertex = fidx.data();
    c.vertex_nbr_start = nbr_start.data();
    c.vertex_nbr = nbr.data();
    return c;
  }
  BoxCore(double hx, double hy, double hz) {
    for (int k = 0; k < 8; ++k)
      v.emplace_back((k & 1 ? hx : -hx), (k & 2 ? hy : -hy), (k & 4 ? hz : -hz));
    for (int a = 0; a < 8; ++a)
      for (int bit : {1, 2, 4})
        if (!(a & bit)) edge_v.push_back({a, a | bit});
    for (const auto& ev : edge_v) {
      e.push_back({v[ev[0]], v[ev[1]] - v[ev[0]]});
      e2.push_back((v[ev[1]] - v[ev[0]]).squaredNorm());
    }
    // Faces: -x, +x, -y, +y, -z, +z, counter-clockwise about their outward normal.
    const std::vector<std::vector<int>> faces = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
    const Vec3 normals[] = {-Vec3::UnitX(), Vec3::UnitX(), -Vec3::UnitY(),
                            Vec3::UnitY(),  -Vec3::UnitZ(), Vec3::UnitZ()};
    for (size_t k = 0; k < faces.size(); ++k) {
      fstart.push_back(static_cast<int>(fidx.size()));
      fcount.push_back(static_cast<int>(faces[k].size()));
      for (int i : faces[k]) fidx.push_back(i);
      f.push_back({normals[k], normals[k].dot(v[faces[k][0]])});
      // Counter-clockwise about the outward normal.
      const Vec3 c = (v[faces[k][1]] - v[faces[k][0]]).cross(v[faces[k][2]] - v[faces[k][1]]);
      EXPECT_GT(c.dot(normals[k]), 0) << "face " << k;
    }
    for (int a = 0; a < 8; ++a) {
      for (const auto& ev : edge_v) {
        if (ev[0] == a) nbr.push_back(ev[1]);
        if (ev[1] == a) nbr.push_back(ev[0]);
      }
      nbr_start.push_back(static_cast<int>(nbr.size()));
    }
  }
  // Every face, then every edge, as candidates (no vertices: the core has edges).
  std::vector<std::int32_t> all_candidates() const {
    std::vector<std::int32_t> c;
    for (size_t k = 0; k < f.size(); ++k) c.push_back(static_cast<std::int32_t>(k));
    for (size_t k = 0; k < e.size(); ++k) c.push_back(static_cast<std::int32_t>(k));
    return c;
  }
  // Exact distance from a point outside the box (m).
  double distance(const Vec3& p) const {
    const Vec3 h = v[7];
    return (p.cwiseAbs() - h).cwiseMax(0.0).norm();
  }
};

TEST(ContactKernels, VertexSegmentMatchesTheReferenceVertexEdge) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-1, 1);
  for (double k : kScales) {
    for (int n = 0; n < 2000; ++n) {
      const Vec3 a = k * Vec3(U(rng), U(rng), U(rng)), b0 = k * Vec3(U(rng), U(rng), U(rng));
      const Vec3 b1 = k * Vec3(U(rng), U(rng), U(rng));
      const Vec3 d = b1 - b0;
      const SegmentPoint s = vertex_segment(a, b0, d, d.squaredNorm());
      const FeatureHit ref = vertex_edge(a, b0, b1);
      EXPECT_EQ(s.interior, ref.valid) << n;
      EXPECT_NEAR(s.dist2, ref.dist2, 1e-13 * k * k);
      EXPECT_NEAR((s.p - ref.pb).norm(), 0.0, 1e-14 * k);
      if (!s.interior) {
        // The end point as the engine computes it (b0 + 1 * d at t = 1: b1 up to rounding).
        EXPECT_NEAR((s.p - (s.at_start ? b0 : b1)).norm(), 0.0, 1e-15 * k) << n;
      }
    }
  }
}

TEST(ContactKernels, EdgeEdgeContactIsTheReferenceInteriorRule) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(-1, 1);
  for (double k : kScales) {
    int valid = 0;
    for (int n = 0; n < 4000; ++n) {
      const Vec3 a0 = k * Vec3(U(rng), U(rng), U(rng)), a1 = k * Vec3(U(rng), U(rng), U(rng));
      const Vec3 b0 = k * Vec3(U(rng), U(rng), U(rng)), b1 = k * Vec3(U(rng), U(rng), U(rng));
      const EdgeWorld A{a0, a1 - a0}, B{b0, b1 - b0};
      const FeatureHit ref = edge_edge(a0, a1, b0, b1);
      const double true_d = std::sqrt(segment_segment_dist2(a0, a1, b0, b1));
      for (double rsum : {0.1 * k, 0.5 * k, 4.0 * k}) {
        Vec3 pa = Vec3::Zero(), pb = Vec3::Zero();
        double d2 = -1, gap = -1;
        const bool hit =
            edge_edge_contact(A, A.d.squaredNorm(), B, B.d.squaredNorm(), rsum, &pa, &pb, &d2, &gap);
        // Touching interior pairs are exactly the reference's valid pairs within rsum.
        EXPECT_EQ(hit, ref.valid && ref.dist2 < rsum * rsum) << n << " rsum " << rsum;
        if (hit) {
          ++valid;
          EXPECT_NEAR((pa - ref.pa).norm(), 0.0, 1e-12 * k);
          EXPECT_NEAR((pb - ref.pb).norm(), 0.0, 1e-12 * k);
          EXPECT_NEAR(d2, ref.dist2, 1e-12 * k * k);
        } else {
          // gap bounds the segments' distance minus rsum from below.
          EXPECT_LE(gap, true_d - rsum + 1e-12 * k) << n << " rsum " << rsum;
        }
      }
    }
    EXPECT_GT(valid, 500);  // the sample exercises both branches
  }
}

TEST(ContactKernels, VertexCorePointIsTheClosestPointOfTheCore) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-1, 1);
  for (double k : kScales) {
    const BoxCore box(0.5 * k, 0.2 * k, 0.1 * k);
    const CoreFeatures core = box.view();
    const std::vector<std::int32_t> cand = box.all_candidates();
    int faces = 0, edges = 0, vertices = 0;
    for (int n = 0; n < 3000; ++n) {
      const Vec3 a = k * Vec3(U(rng), 0.5 * U(rng), 0.3 * U(rng));
      const double dist = box.distance(a);
      if (dist <= 1e-6 * k) continue;  // inside or on the core: no closest point to check
      const double rsum = 0.05 * k + std::abs(U(rng)) * 0.3 * k;
      CorePoint first{};
      bool first_hit = false;
      double first_gap = 0;
      for (std::uint16_t h0 = 0; h0 < 6; ++h0) {
        std::uint16_t hint = h0;
        CorePoint p{};
        double gap = -1;
        const bool hit = vertex_core_point(a, rsum, cand.data(), 6, 12, 0, core, &hint, &p, &gap);
        if (h0 == 0) {
          first = p;
          first_hit = hit;
          first_gap = gap;
        } else {  // the hint changes nothing but the search order
          ASSERT_EQ(hit, first_hit);
          if (hit) {
            EXPECT_EQ(p.p, first.p);
            EXPECT_EQ(p.dist2, first.dist2);
            EXPECT_EQ(p.kind, first.kind);
            EXPECT_EQ(p.feature, first.feature);
          } else {
            EXPECT_EQ(gap, first_gap);
          }
        }
      }
      if (first_hit) {
        EXPECT_NEAR(std::sqrt(first.dist2), dist, 1e-12 * k) << n;
        EXPECT_NEAR(box.distance(first.p), 0.0, 1e-12 * k) << n;  // on the core's surface
        faces += first.kind == FeatureKind::face;
        edges += first.kind == FeatureKind::edge;
        vertices += first.kind == FeatureKind::vertex;
      } else {
        // Ruled out by a face plane: the vertex sphere cannot reach the core.
        EXPECT_GE(first_gap, 0.0);
        EXPECT_LE(first_gap, dist - rsum + 1e-12 * k);
      }
    }
    EXPECT_GT(faces, 50);
    EXPECT_GT(edges, 50);
    EXPECT_GT(vertices, 10);
  }
}

TEST(ContactKernels, EdgeConeAndMutualVertexPairs) {
  const BoxCore box(1, 1, 1);
  // Edge 0 runs from vertex 0 (-1,-1,-1) to vertex 1 (+1,-1,-1), between the
  // faces -y (normal -y) and -z (normal -z).
  const Vec3 n1 = -Vec3::UnitY(), n2 = -Vec3::UnitZ();
  const Vec3 e = box.e[0].d;
  ASSERT_EQ(e, Vec3(2, 0, 0));
  auto cone = [&](const Vec3& dir) { return edge_in_cone(n1, n2, e, e.squaredNorm(), dir, dir.squaredNorm()); };
  EXPECT_TRUE(cone(Vec3(0, -1, -1)));     // the bisector
  EXPECT_TRUE(cone(Vec3(0, -1, -1e-3)));  // near the -y face's normal
  EXPECT_FALSE(cone(Vec3(0, 1, -1)));     // into the core past the -z face
  EXPECT_FALSE(cone(Vec3(0, 1, 1)));      // into the core
  EXPECT_FALSE(edge_in_cone(n1, n1, e, e.squaredNorm(), Vec3(0, -1, 0), 1));  // coplanar faces: no edge
  // Vertex 0's normal cone is the octant (-,-,-): a vertex beyond it along the
  // diagonal is mutual, one beside an edge is not (a closer edge point exists).
  BoxCore two = box;
  two.v.push_back(Vec3(-2, -2, -2));
  two.v.push_back(Vec3(0, -2, -2));
  const CoreFeatures c2 = two.view();
  EXPECT_TRUE(vertex_pair_mutual(0, 8, c2));
  EXPECT_FALSE(vertex_pair_mutual(0, 9, c2));
}

TEST(ContactKernels, EdgePairMayTouchKeepsEveryPairThatCanTouchSoon) {
  // Crossing edges 1e-3 apart, one closest-point parameter just outside [0, 1]:
  // listed while a margin can bring it inside, not when far outside.
  const Vec3 a0(0, 0, 0), a1(1, 0, 0);
  EXPECT_TRUE(edge_pair_may_touch(a0, a1, Vec3(0.5, -0.5, 1e-3), Vec3(0.5, 0.5, 1e-3), 1e-4, 1e-3));
  EXPECT_TRUE(edge_pair_may_touch(a0, a1, Vec3(1.001, -0.5, 1e-3), Vec3(1.001, 0.5, 1e-3), 1e-4, 1e-3));
  EXPECT_FALSE(edge_pair_may_touch(a0, a1, Vec3(1.005, -0.5, 1e-3), Vec3(1.005, 0.5, 1e-3), 1e-4, 1e-3));
  EXPECT_FALSE(edge_pair_may_touch(a0, a1, Vec3(0.5, -0.5, 1), Vec3(0.5, 0.5, 1), 1e-4, 1e-3));  // far
}

}  // namespace
}  // namespace tube
