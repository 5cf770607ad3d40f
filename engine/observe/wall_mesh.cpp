#include "observe/wall_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tube {

namespace {

constexpr double kParallel = 0.999;  // |cos| between a plane's normal and an axis: parallel

// Two unit vectors completing n to a right-handed frame (u, v, n).
void frame(const Vec3& n, Vec3& u, Vec3& v) {
  const Vec3 a = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  u = n.cross(a).normalized();
  v = n.cross(u);
}

}  // namespace

WallMeshTopology wall_mesh_topology(const std::vector<WallShape>& walls) {
  WallMeshTopology t;
  const int k = kWallSegments;
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const auto first = static_cast<std::int32_t>(t.point_wall.size());
    if (walls[w].cylinder) {
      // Points: ring low (0..k-1), ring high (k..2k-1); inward-facing quads.
      for (int i = 0; i < 2 * k; ++i) t.point_wall.push_back(static_cast<std::int32_t>(w));
      for (int i = 0; i < k; ++i) {
        const std::int32_t a = first + i, b = first + (i + 1) % k, c = a + k, d = b + k;
        t.triangles.push_back({a, c, b});
        t.triangles.push_back({b, c, d});
      }
    } else {
      // Points: the centre, then the rim; (u, v, n) right-handed, so centre, rim i,
      // rim i+1 is counter-clockwise seen from the n side.
      for (int i = 0; i <= k; ++i) t.point_wall.push_back(static_cast<std::int32_t>(w));
      for (int i = 0; i < k; ++i) t.triangles.push_back({first, first + 1 + i, first + 1 + (i + 1) % k});
    }
  }
  return t;
}

std::vector<float> wall_mesh_points(const std::vector<WallShape>& walls, const std::vector<Vec3>& wall_points,
                                    const std::vector<Vec3>& body_centres, const std::vector<double>& body_reach) {
  // The bodies' bounding box (their reach included).
  const double inf = std::numeric_limits<double>::infinity();
  Vec3 lo = Vec3::Constant(inf), hi = Vec3::Constant(-inf);
  for (std::size_t b = 0; b < body_centres.size(); ++b) {
    const double r = b < body_reach.size() ? body_reach[b] : 0.0;
    lo = lo.cwiseMin(body_centres[b] - Vec3::Constant(r));
    hi = hi.cwiseMax(body_centres[b] + Vec3::Constant(r));
  }
  const bool no_bodies = body_centres.empty();
  if (no_bodies) lo = hi = Vec3::Zero();
  const Vec3 box_centre = 0.5 * (lo + hi);
  const double diagonal = std::max((hi - lo).norm(), 1e-3);
  const int k = kWallSegments;
  std::vector<float> out;
  auto put = [&](const Vec3& p) {
    out.push_back(static_cast<float>(p.x()));
    out.push_back(static_cast<float>(p.y()));
    out.push_back(static_cast<float>(p.z()));
  };
  for (std::size_t w = 0; w < walls.size(); ++w) {
    const WallShape& s = walls[w];
    const Vec3& p = wall_points[w];
    if (!s.cylinder) {
      const Vec3 n = s.normal.normalized();
      Vec3 centre = box_centre - (box_centre - p).dot(n) * n;
      double radius = 0.6 * diagonal;
      for (std::size_t c = 0; c < walls.size(); ++c) {
        if (!walls[c].cylinder) continue;
        const Vec3 ax = walls[c].axis.normalized();
        const double cos = ax.dot(n);
        if (std::abs(cos) < kParallel) continue;
        centre = wall_points[c] + ((p - wall_points[c]).dot(n) / cos) * ax;
        radius = 1.1 * walls[c].radius;
        break;
      }
      Vec3 u, v;
      frame(n, u, v);
      put(centre);
      for (int i = 0; i < k; ++i) {
        const double a = 2 * M_PI * i / k;
        put(centre + radius * (std::cos(a) * u + std::sin(a) * v));
      }
      continue;
    }
    const Vec3 ax = s.axis.normalized();
    double tmin = inf, tmax = -inf;
    for (std::size_t b = 0; b < body_centres.size(); ++b) {
      const double t = (body_centres[b] - p).dot(ax), r = b < body_reach.size() ? body_reach[b] : 0.0;
      tmin = std::min(tmin, t - r);
      tmax = std::max(tmax, t + r);
    }
    if (no_bodies) tmin = tmax = 0;
    double t_lo = tmin, t_hi = tmax + 0.5 * s.radius;
    bool closed_below = false;
    for (std::size_t c = 0; c < walls.size(); ++c) {
      if (walls[c].cylinder) continue;
      const Vec3 n = walls[c].normal.normalized();
      const double cos = n.dot(ax), t = (wall_points[c] - p).dot(ax);
      if (cos >= kParallel && t <= tmax && (!closed_below || t > t_lo)) {
        t_lo = t;  // a floor under the bodies
        closed_below = true;
      }
      if (cos <= -kParallel && t >= tmin) t_hi = std::min(t_hi, t);  // a lid over them
    }
    if (!(t_hi > t_lo)) t_hi = t_lo + s.radius;
    Vec3 u, v;
    frame(ax, u, v);
    for (const double t : {t_lo, t_hi}) {
      for (int i = 0; i < k; ++i) {
        const double a = 2 * M_PI * i / k;
        put(p + t * ax + s.radius * (std::cos(a) * u + std::sin(a) * v));
      }
    }
  }
  return out;
}

}  // namespace tube
