#include "observe/surface_mesh.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace tube {

namespace {

// Unit icosahedron: 12 vertices (0, +-1, +-g) cyclically, g the golden ratio,
// scaled to the unit sphere; 20 faces counter-clockwise seen from outside.
const std::array<Vec3, 12>& icosahedron_vertices() {
  static const std::array<Vec3, 12> v = [] {
    const double g = (1 + std::sqrt(5.0)) / 2;
    std::array<Vec3, 12> p = {Vec3(-1, g, 0), Vec3(1, g, 0),   Vec3(-1, -g, 0), Vec3(1, -g, 0),
                              Vec3(0, -1, g), Vec3(0, 1, g),   Vec3(0, -1, -g), Vec3(0, 1, -g),
                              Vec3(g, 0, -1), Vec3(g, 0, 1),   Vec3(-g, 0, -1), Vec3(-g, 0, 1)};
    for (Vec3& x : p) x.normalize();
    return p;
  }();
  return v;
}
constexpr std::array<std::array<std::int32_t, 3>, 20> kIcosahedronFaces = {{
    {0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
    {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
    {3, 8, 9},  {4, 9, 5},  {2, 4, 11},  {6, 2, 10}, {8, 6, 7},   {9, 8, 1}}};

// Where the planes of the faces around a core vertex meet once each is pushed out
// by r: the offset d with n_f . d = r for every distinct face normal n_f, in the
// least-squares sense (normal equations sum n n^T d = r sum n, minimum norm when
// singular), capped at kMaxInflation r.
Vec3 inflation(const std::vector<Vec3>& normals, double r) {
  if (normals.empty() || r <= 0) return Vec3::Zero();
  std::vector<Vec3> distinct;
  for (const Vec3& n : normals) {
    bool seen = false;
    for (const Vec3& m : distinct) seen = seen || n.dot(m) > 1 - 1e-12;  // coplanar faces
    if (!seen) distinct.push_back(n);
  }
  Mat3 a = Mat3::Zero();
  Vec3 rhs = Vec3::Zero();
  for (const Vec3& n : distinct) {
    a += n * n.transpose();
    rhs += r * n;
  }
  // Pseudo-inverse of the symmetric 3 x 3 matrix from its eigenvectors: directions
  // no face constrains (eigenvalue ~ 0) get no offset.
  const Eigen::SelfAdjointEigenSolver<Mat3> es(a);
  const Vec3 lambda = es.eigenvalues();
  Vec3 d = Vec3::Zero();
  for (int k = 0; k < 3; ++k) {
    if (lambda[k] > 1e-9 * lambda.maxCoeff()) {
      const Vec3 u = es.eigenvectors().col(k);
      d += (u.dot(rhs) / lambda[k]) * u;
    }
  }
  if (!d.allFinite()) return Vec3::Zero();
  const double len = d.norm(), cap = kMaxInflation * r;
  if (len > cap) d *= cap / len;
  return d;
}

}  // namespace

ShapeSurface shape_surface(const Shape& s) {
  const std::size_t nv = s.vertices.size();
  if (nv == 0) throw std::invalid_argument("shape_surface: shape '" + s.kind + "' has no vertices");
  ShapeSurface out;
  if (s.faces.empty()) {
    // Vertex spheres: an icosahedron inscribed in each.
    for (std::size_t v = 0; v < nv; ++v) {
      const auto base = static_cast<std::int32_t>(out.points.size());
      for (const Vec3& u : icosahedron_vertices()) {
        out.points.push_back(s.vertices[v] + s.radius * u);
        out.point_vertex.push_back(static_cast<std::int32_t>(v));
      }
      for (const auto& f : kIcosahedronFaces) out.triangles.push_back({base + f[0], base + f[1], base + f[2]});
    }
    return out;
  }
  if (s.face_normals.size() != s.faces.size()) {
    throw std::invalid_argument("shape_surface: shape '" + s.kind + "' has " +
                                std::to_string(s.faces.size()) + " faces but " +
                                std::to_string(s.face_normals.size()) + " face normals");
  }
  std::vector<std::vector<Vec3>> around(nv);  // normals of the faces at each vertex
  for (std::size_t f = 0; f < s.faces.size(); ++f) {
    const std::vector<int>& face = s.faces[f];
    if (face.size() < 3) {
      throw std::invalid_argument("shape_surface: shape '" + s.kind + "': face " + std::to_string(f) +
                                  " has " + std::to_string(face.size()) + " vertices");
    }
    for (const int v : face) {
      if (v < 0 || static_cast<std::size_t>(v) >= nv) {
        throw std::invalid_argument("shape_surface: shape '" + s.kind + "': face " +
                                    std::to_string(f) + " uses vertex " + std::to_string(v) +
                                    " of " + std::to_string(nv));
      }
      around[static_cast<std::size_t>(v)].push_back(s.face_normals[f]);
    }
    for (std::size_t k = 1; k + 1 < face.size(); ++k) out.triangles.push_back({face[0], face[k], face[k + 1]});
  }
  for (std::size_t v = 0; v < nv; ++v) {
    out.points.push_back(s.vertices[v] + inflation(around[v], s.radius));
    out.point_vertex.push_back(static_cast<std::int32_t>(v));
  }
  return out;
}

SurfaceMesh build_surface_mesh(std::span<const Shape> shapes, std::span<const int> body_shape) {
  std::vector<ShapeSurface> surfaces;
  surfaces.reserve(shapes.size());
  for (const Shape& s : shapes) surfaces.push_back(shape_surface(s));
  std::size_t points = 0, triangles = 0;
  for (std::size_t b = 0; b < body_shape.size(); ++b) {
    const int k = body_shape[b];
    if (k < 0 || static_cast<std::size_t>(k) >= shapes.size()) {
      throw std::invalid_argument("build_surface_mesh: body " + std::to_string(b) + " has shape " +
                                  std::to_string(k) + " of " + std::to_string(shapes.size()));
    }
    points += surfaces[static_cast<std::size_t>(k)].points.size();
    triangles += surfaces[static_cast<std::size_t>(k)].triangles.size();
  }
  if (points > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw std::invalid_argument("build_surface_mesh: " + std::to_string(points) +
                                " points do not fit 32-bit indices");
  }
  SurfaceMesh m;
  m.triangles.reserve(triangles);
  m.point_body.reserve(points);
  m.point_vertex.reserve(points);
  m.body_points.reserve(points);
  m.first_point.reserve(body_shape.size() + 1);
  for (std::size_t b = 0; b < body_shape.size(); ++b) {
    const ShapeSurface& s = surfaces[static_cast<std::size_t>(body_shape[b])];
    const auto base = static_cast<std::int32_t>(m.body_points.size());
    m.first_point.push_back(base);
    for (const auto& t : s.triangles) m.triangles.push_back({base + t[0], base + t[1], base + t[2]});
    m.body_points.insert(m.body_points.end(), s.points.begin(), s.points.end());
    m.point_vertex.insert(m.point_vertex.end(), s.point_vertex.begin(), s.point_vertex.end());
    m.point_body.insert(m.point_body.end(), s.points.size(), static_cast<std::int32_t>(b));
  }
  m.first_point.push_back(static_cast<std::int32_t>(m.body_points.size()));
  return m;
}

void place_surface_points(const SurfaceMesh& mesh, std::span<const Vec3> position,
                          std::span<const Quat> orientation, std::span<const Vec3> velocity,
                          std::span<const Vec3> angular_velocity, std::vector<float>* points,
                          std::vector<float>* point_velocity) {
  const std::size_t n = mesh.first_point.empty() ? 0 : mesh.first_point.size() - 1;
  if (position.size() != n || orientation.size() != n || velocity.size() != n ||
      angular_velocity.size() != n) {
    throw std::invalid_argument("place_surface_points: the mesh has " + std::to_string(n) +
                                " bodies, the state " + std::to_string(position.size()) + " positions, " +
                                std::to_string(orientation.size()) + " orientations, " +
                                std::to_string(velocity.size()) + " velocities and " +
                                std::to_string(angular_velocity.size()) + " angular velocities");
  }
  const std::size_t p = mesh.body_points.size();
  points->resize(3 * p);
  point_velocity->resize(3 * p);
  float* x = points->data();
  float* u = point_velocity->data();
  for (std::size_t b = 0; b < n; ++b) {
    const Mat3 rot = orientation[b].normalized().toRotationMatrix();
    for (auto i = static_cast<std::size_t>(mesh.first_point[b]);
         i < static_cast<std::size_t>(mesh.first_point[b + 1]); ++i) {
      const Vec3 arm = rot * mesh.body_points[i];  // m, world frame
      const Vec3 xi = position[b] + arm;
      const Vec3 vi = velocity[b] + angular_velocity[b].cross(arm);
      for (int c = 0; c < 3; ++c) {
        x[3 * i + c] = static_cast<float>(xi[c]);
        u[3 * i + c] = static_cast<float>(vi[c]);
      }
    }
  }
}

}  // namespace tube
