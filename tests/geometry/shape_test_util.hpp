// Independent references for the shape tests (shape_test.cpp,
// shell_sector_test.cpp): the Steiner volume by other means and a grid
// quadrature of the signed-distance field, with the helpers they share.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "geometry/shape.hpp"

namespace tube::shape_test {

inline constexpr double kPi = std::numbers::pi;

using Faces = std::vector<std::vector<int>>;

inline double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

inline Vec3 sorted(Vec3 v) {
  std::sort(v.data(), v.data() + 3);
  return v;
}

inline Vec3 sorted_eigenvalues(const Mat3& m) {
  return sorted(Eigen::SelfAdjointEigenSolver<Mat3>(m).eigenvalues());
}

// Unit normal of a (planar, convex) face from its first three vertices.
inline Vec3 face_normal(const std::vector<Vec3>& v, const std::vector<int>& f) {
  return (v[f[1]] - v[f[0]]).cross(v[f[2]] - v[f[0]]).normalized();
}

// Flip every face whose normal points towards the vertex mean (test inputs only).
inline Faces orient_outward(const std::vector<Vec3>& v, Faces faces) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : v) c += p;
  c /= static_cast<double>(v.size());
  for (auto& f : faces)
    if (face_normal(v, f).dot(v[f[0]] - c) < 0) std::reverse(f.begin(), f.end());
  return faces;
}

// ---------- Independent Steiner volume --------------------------------------------
// V_core by the divergence theorem (1/3 sum_f A_f n_f . p_f), S = sum A_f,
// M = sum_edges len * acos(n1 . n2) / 2.
inline double steiner_volume(const std::vector<Vec3>& v, const Faces& faces, double r) {
  double vcore = 0, area = 0, mean_curv = 0;
  std::vector<Vec3> n(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    n[f] = face_normal(v, faces[f]);
    double a = 0;
    for (std::size_t k = 1; k + 1 < faces[f].size(); ++k)
      a += 0.5 * (v[faces[f][k]] - v[faces[f][0]]).cross(v[faces[f][k + 1]] - v[faces[f][0]]).norm();
    area += a;
    vcore += a * n[f].dot(v[faces[f][0]]) / 3.0;
  }
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (std::size_t k = 0; k < faces[f].size(); ++k) {
      const int a = faces[f][k], b = faces[f][(k + 1) % faces[f].size()];
      if (a > b) continue;
      for (std::size_t g = 0; g < faces.size(); ++g)
        for (std::size_t j = 0; j < faces[g].size(); ++j)
          if (faces[g][j] == b && faces[g][(j + 1) % faces[g].size()] == a)
            mean_curv += (v[b] - v[a]).norm() *
                         std::acos(std::clamp(n[f].dot(n[g]), -1.0, 1.0)) / 2.0;
    }
  return vcore + area * r + mean_curv * r * r + 4.0 / 3.0 * kPi * r * r * r;
}

// ---------- Grid quadrature of a signed-distance field ----------------------------
struct GridMoments {
  double volume = 0;
  Vec3 centroid = Vec3::Zero();
  Mat3 inertia = Mat3::Zero();  // about the centroid, per unit density
};

// Midpoint rule on cubic cells of side h over [lo, hi], weight
// clamp(1/2 - sd/h, 0, 1) (a linear ramp across the surface, so the O(h) boundary
// error cancels to O(h^2)). Moments taken about the box centre, summed per slice.
GridMoments grid_moments(const std::function<double(const Vec3&)>& sd, const Vec3& lo,
                         const Vec3& hi, double h) {
  const Vec3 o = 0.5 * (lo + hi);
  const Eigen::Array3i n = ((hi - lo) / h).array().ceil().cast<int>();
  double vol = 0;
  Vec3 m1 = Vec3::Zero();
  Mat3 s = Mat3::Zero();
  for (int k = 0; k < n[2]; ++k) {
    double sv = 0;
    Vec3 sm = Vec3::Zero();
    Mat3 ss = Mat3::Zero();
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const Vec3 x = lo + h * Vec3(i + 0.5, j + 0.5, k + 0.5);
        const double w = std::clamp(0.5 - sd(x) / h, 0.0, 1.0);
        if (w == 0) continue;
        const Vec3 d = x - o;
        sv += w;
        sm += w * d;
        ss += w * (d * d.transpose());
      }
    vol += sv;
    m1 += sm;
    s += ss;
  }
  const double dv = h * h * h;
  GridMoments g;
  g.volume = vol * dv;
  const Vec3 c = m1 / vol;
  g.centroid = o + c;
  const Mat3 sc = s * dv - g.volume * (c * c.transpose());
  g.inertia = sc.trace() * Mat3::Identity() - sc;
  return g;
}

// Signed distance to a convex polyhedral core swept by r (outside: distance to the
// nearest face polygon; inside the core: max plane distance, which is exact there).
struct RoundedPolyhedronSd {
  std::vector<Vec3> v;
  Faces faces;
  std::vector<Vec3> n;
  double r;
  RoundedPolyhedronSd(std::vector<Vec3> vv, Faces ff, double rr)
      : v(std::move(vv)), faces(std::move(ff)), r(rr) {
    for (const auto& f : faces) n.push_back(face_normal(v, f));
  }
  static double segment_distance(const Vec3& p, const Vec3& a, const Vec3& b) {
    const Vec3 ab = b - a;
    const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    return (p - (a + t * ab)).norm();
  }
  double operator()(const Vec3& p) const {
    double dmax = -1e300;
    double best = 1e300;
    for (std::size_t f = 0; f < faces.size(); ++f) {
      const double d = n[f].dot(p - v[faces[f][0]]);
      dmax = std::max(dmax, d);
      if (d <= 0) continue;
      const Vec3 pp = p - d * n[f];
      bool inside = true;
      double edge_best = 1e300;
      const auto& face = faces[f];
      for (std::size_t k = 0; k < face.size(); ++k) {
        const Vec3& a = v[face[k]];
        const Vec3& b = v[face[(k + 1) % face.size()]];
        if ((b - a).cross(pp - a).dot(n[f]) < 0) inside = false;
        edge_best = std::min(edge_best, segment_distance(p, a, b));
      }
      best = std::min(best, inside ? d : edge_best);
    }
    return (dmax <= 0 ? dmax : best) - r;
  }
};

inline void expect_grid_matches(const Shape& s, double h, double tol) {
  const RoundedPolyhedronSd sd(s.vertices, s.faces, s.radius);
  Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
  for (const Vec3& p : s.vertices) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo -= Vec3::Constant(s.radius + 2 * h);
  hi += Vec3::Constant(s.radius + 2 * h);
  const GridMoments g = grid_moments(std::cref(sd), lo, hi, h);
  EXPECT_LT(rel(g.volume, s.volume), tol) << "grid " << g.volume << " exact " << s.volume;
  // Body frame: centroid at the origin, inertia diagonal.
  EXPECT_LT(g.centroid.norm(), tol * s.bounding_radius);
  const Vec3 ge = sorted_eigenvalues(g.inertia);
  const Vec3 se = sorted(s.principal_inertia);
  for (int k = 0; k < 3; ++k)
    EXPECT_LT(rel(ge[k], se[k]), tol) << "moment " << k << ": grid " << ge[k] << " exact " << se[k];
  std::printf("  grid (h = %.3g): volume rel err %.2e, principal moments rel err %.2e %.2e %.2e\n",
              h, rel(g.volume, s.volume), rel(ge[0], se[0]), rel(ge[1], se[1]), rel(ge[2], se[2]));
}

// Expect std::invalid_argument whose message contains `needle`.
inline void expect_invalid(const std::function<void()>& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "no exception; expected one mentioning \"" << needle << "\"";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message \"" << e.what() << "\" lacks \"" << needle << "\"";
  }
}

}  // namespace tube::shape_test
