// Shape builders: sphere, rounded box, general convex spheropolyhedron and the
// shell sector of DESIGN.md section 2. Each validates its input (throwing
// std::invalid_argument with a message naming the offending face / vertex /
// parameter), computes exact mass properties (mass_properties.cpp) and returns the
// shape in its BODY frame: origin at the centroid, axes along the principal axes.
// All lengths in m; all tolerances are relative to the shape's size, so a shape
// described in mm or km validates exactly like the same shape in m.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

#include <Eigen/Eigenvalues>

#include "geometry/polyhedron_detail.hpp"
#include "geometry/shape.hpp"

namespace tube {
namespace {

// Relative tolerance (times the core size L = max distance of a vertex from the
// vertex mean) for planarity, convexity and convex-polygon checks. Builders place
// vertices to ~1e-16 L; user input must be planar/convex to 1e-9 L, which is far
// below any physical significance and keeps the exact mass decomposition valid.
constexpr double kRelTol = 1e-9;
// Relative off-diagonal size below which an inertia tensor counts as diagonal, so
// the input axes are kept (boxes, shell sectors keep their natural axes).
constexpr double kDiagonalTol = 1e-12;

std::string fmt(double x) {
  std::ostringstream os;
  os.precision(9);
  os << x;
  return os.str();
}

[[noreturn]] void fail(const char* who, const std::string& what) {
  throw std::invalid_argument(std::string(who) + ": " + what);
}

// Validate a convex polyhedral core (see make_convex_polyhedron in shape.hpp).
// Returns the unique undirected edges in order of first appearance, (a, b) as met
// in the first face that lists them.
std::vector<std::array<int, 2>> validate_polyhedron(const char* who,
                                                    const std::vector<Vec3>& vertices,
                                                    const std::vector<std::vector<int>>& faces,
                                                    double r) {
  if (!std::isfinite(r) || !(r > 0))
    fail(who, "rounding radius must be > 0 (got " + fmt(r) +
                  "); vertices need spheres for contacts");
  const int nv = static_cast<int>(vertices.size());
  const int nf = static_cast<int>(faces.size());
  if (nv < 4) fail(who, "need at least 4 vertices (got " + std::to_string(nv) + ")");
  if (nf < 4) fail(who, "need at least 4 faces (got " + std::to_string(nf) + ")");
  for (int i = 0; i < nv; ++i)
    if (!vertices[static_cast<std::size_t>(i)].allFinite())
      fail(who, "vertex " + std::to_string(i) + " is not finite");

  // Face index lists.
  std::vector<int> used(static_cast<std::size_t>(nv), 0);
  for (int f = 0; f < nf; ++f) {
    const auto& face = faces[static_cast<std::size_t>(f)];
    const std::string fs = "face " + std::to_string(f);
    if (face.size() < 3)
      fail(who, fs + " has " + std::to_string(face.size()) + " vertices (need >= 3)");
    std::set<int> seen;
    for (int i : face) {
      if (i < 0 || i >= nv)
        fail(who, fs + " refers to vertex " + std::to_string(i) + ", outside [0, " +
                      std::to_string(nv) + ")");
      if (!seen.insert(i).second)
        fail(who, fs + " lists vertex " + std::to_string(i) + " twice");
      ++used[static_cast<std::size_t>(i)];
    }
  }
  for (int i = 0; i < nv; ++i)
    if (!used[static_cast<std::size_t>(i)])
      fail(who, "vertex " + std::to_string(i) + " is not used by any face");

  // Closed, consistently oriented 2-manifold: each directed edge once, and its
  // reverse in exactly one other face.
  detail::HalfEdgeMap he;
  int dup_face = -1;
  detail::DirectedEdgeKey dup{};
  if (!detail::build_half_edges(faces, he, &dup_face, &dup))
    fail(who, "edge (" + std::to_string(dup.first) + " -> " + std::to_string(dup.second) +
                  ") occurs twice in the same direction (in face " + std::to_string(dup_face) +
                  " and face " + std::to_string(he.at(dup).face) +
                  "): faces must all be counter-clockwise seen from outside, each edge shared "
                  "by exactly two faces");
  std::vector<std::array<int, 2>> edges;
  for (int f = 0; f < nf; ++f) {
    const auto& face = faces[static_cast<std::size_t>(f)];
    for (std::size_t k = 0; k < face.size(); ++k) {
      const int a = face[k];
      const int b = face[(k + 1) % face.size()];
      const auto it = he.find({b, a});
      if (it == he.end())
        fail(who, "open mesh: edge (" + std::to_string(a) + ", " + std::to_string(b) +
                      ") of face " + std::to_string(f) + " has no neighbouring face");
      if (it->second.face < f) continue;  // already recorded from the other face
      edges.push_back({a, b});
    }
  }
  // Every vertex must have a single closed fan of faces around it.
  for (int v = 0; v < nv; ++v) {
    int f0 = -1, pos = -1;
    for (int f = 0; f < nf && f0 < 0; ++f) {
      const auto& face = faces[static_cast<std::size_t>(f)];
      for (std::size_t k = 0; k < face.size(); ++k)
        if (face[k] == v) {
          f0 = f;
          pos = static_cast<int>(k);
          break;
        }
    }
    int f = f0, count = 0;
    do {
      const auto& face = faces[static_cast<std::size_t>(f)];
      const int w = face[(static_cast<std::size_t>(pos) + 1) % face.size()];
      const detail::HalfEdge& g = he.at({w, v});
      f = g.face;
      pos = static_cast<int>((static_cast<std::size_t>(g.pos) + 1) %
                             faces[static_cast<std::size_t>(f)].size());
      ++count;
    } while (f != f0 && count <= nf);
    if (count != used[static_cast<std::size_t>(v)])
      fail(who, "vertex " + std::to_string(v) +
                    " is not a manifold vertex (its faces do not form one closed fan)");
  }
  const int ne = static_cast<int>(edges.size());
  if (nv - ne + nf != 2)
    fail(who, "not a closed genus-0 surface: V - E + F = " + std::to_string(nv - ne + nf) +
                  " (expected 2)");

  // Size scale and relative tolerances.
  Vec3 mean = Vec3::Zero();
  for (const Vec3& v : vertices) mean += v;
  mean /= static_cast<double>(nv);
  double size = 0;
  for (const Vec3& v : vertices) size = std::max(size, (v - mean).norm());
  if (!(size > 0)) fail(who, "all vertices coincide");
  const double tol = kRelTol * size;

  // Each face: non-degenerate, planar, convex polygon; then the core convex.
  for (int f = 0; f < nf; ++f) {
    const auto& face = faces[static_cast<std::size_t>(f)];
    const std::string fs = "face " + std::to_string(f);
    std::vector<Vec3> q;
    for (int i : face) q.push_back(vertices[static_cast<std::size_t>(i)] - mean);
    // Newell normal (twice the vector area) and the face's vertex mean c.
    Vec3 s = Vec3::Zero();
    Vec3 c = Vec3::Zero();
    for (std::size_t k = 0; k < q.size(); ++k) {
      s += q[k].cross(q[(k + 1) % q.size()]);
      c += q[k];
    }
    c /= static_cast<double>(q.size());
    const double twice_area = s.norm();
    if (!(twice_area > 1e-12 * size * size)) fail(who, fs + " has (near) zero area");
    const Vec3 n = s / twice_area;
    for (std::size_t k = 0; k < q.size(); ++k) {
      const double d = n.dot(q[k] - c);
      if (std::abs(d) > tol)
        fail(who, fs + " is not planar: vertex " + std::to_string(face[k]) + " is " +
                      fmt(d) + " m off its plane (tolerance " + fmt(tol) + " m = " +
                      fmt(kRelTol) + " x size)");
    }
    for (std::size_t k = 0; k < q.size(); ++k) {
      const Vec3 e1 = q[k] - q[(k + q.size() - 1) % q.size()];
      const Vec3 e2 = q[(k + 1) % q.size()] - q[k];
      if (e1.cross(e2).dot(n) < -kRelTol * e1.norm() * e2.norm())
        fail(who, fs + " is not a convex polygon (reflex corner at vertex " +
                      std::to_string(face[k]) + ")");
    }
    // Outward normal and convexity: every other vertex on the inner side.
    int outside = -1, n_out = 0, n_other = 0;
    double d_out = 0;
    std::vector<char> in_face(static_cast<std::size_t>(nv), 0);
    for (int i : face) in_face[static_cast<std::size_t>(i)] = 1;
    for (int j = 0; j < nv; ++j) {
      if (in_face[static_cast<std::size_t>(j)]) continue;
      ++n_other;
      const double d = n.dot(vertices[static_cast<std::size_t>(j)] - mean - c);
      if (d > tol) {
        ++n_out;
        if (outside < 0 || d > d_out) {
          outside = j;
          d_out = d;
        }
      }
    }
    if (n_other > 0 && n_out == n_other)
      fail(who, fs + " has an inward normal: list its vertices counter-clockwise seen from "
                     "outside");
    if (outside >= 0)
      fail(who, "the core is not convex: vertex " + std::to_string(outside) + " lies " +
                    fmt(d_out) + " m outside the plane of " + fs + " (tolerance " + fmt(tol) +
                    " m)");
  }
  return edges;
}

// Compute mass properties in the input frame and move everything to the body frame.
Shape build_polyhedron(const char* who, const char* kind, const std::vector<Vec3>& vertices,
                       const std::vector<std::vector<int>>& faces, double r) {
  Shape s;
  s.edges = validate_polyhedron(who, vertices, faces, r);
  s.kind = kind;
  s.radius = r;
  s.faces = faces;

  const MassProperties mp = swept_mass_properties(vertices, faces, r);
  if (!(mp.volume > 0)) fail(who, "non-positive volume");
  s.volume = mp.volume;
  s.centroid_local = mp.centroid;

  // Principal axes. A tensor that is already diagonal keeps the input axes (no
  // arbitrary eigenvector choice for symmetric shapes such as boxes); otherwise the
  // eigenvectors, each signed so that its largest-magnitude component is positive
  // (first such index on ties), the third flipped if needed for a right-handed frame.
  const Mat3& I = mp.inertia;
  const double dmax = I.diagonal().cwiseAbs().maxCoeff();
  const double off = std::max({std::abs(I(0, 1)), std::abs(I(0, 2)), std::abs(I(1, 2))});
  Mat3 axes = Mat3::Identity();  // columns: body axes in the local frame
  Vec3 moments = I.diagonal();
  if (off > kDiagonalTol * dmax) {
    const Eigen::SelfAdjointEigenSolver<Mat3> es(I);
    if (es.info() != Eigen::Success) fail(who, "inertia eigen-decomposition failed");
    axes = es.eigenvectors();
    moments = es.eigenvalues();
    for (int c = 0; c < 3; ++c) {
      int imax = 0;
      for (int k = 1; k < 3; ++k)
        if (std::abs(axes(k, c)) > std::abs(axes(imax, c))) imax = k;
      if (axes(imax, c) < 0) axes.col(c) = -axes.col(c);
    }
    if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  }
  s.local_to_body = Quat(Mat3(axes.transpose())).normalized();
  s.principal_inertia = moments;

  const Mat3 rot = s.local_to_body.toRotationMatrix();
  s.vertices.reserve(vertices.size());
  double rmax = 0;
  for (const Vec3& v : vertices) {
    s.vertices.push_back(rot * (v - s.centroid_local));
    rmax = std::max(rmax, s.vertices.back().norm());
  }
  s.bounding_radius = rmax + r;
  s.face_normals.reserve(faces.size());
  for (const auto& face : faces)
    s.face_normals.push_back(detail::newell_vector(s.vertices, face).normalized());
  return s;
}

}  // namespace

Shape make_sphere(double radius) {
  if (!std::isfinite(radius) || !(radius > 0))
    fail("make_sphere", "radius must be > 0 (got " + fmt(radius) + ")");
  Shape s;
  s.kind = "sphere";
  s.radius = radius;
  s.vertices = {Vec3::Zero()};
  s.volume = 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
  s.principal_inertia = Vec3::Constant(0.4 * radius * radius * s.volume);
  s.bounding_radius = radius;
  return s;
}

Shape make_box(const Vec3& size, double rounding_radius) {
  const double r = rounding_radius;
  if (!std::isfinite(r) || !(r > 0))
    fail("make_box", "rounding radius must be > 0 (got " + fmt(r) +
                         "); vertices need spheres for contacts");
  static const char* axis[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    if (!std::isfinite(size[k]) || !(size[k] > 2 * r))
      fail("make_box", std::string("size.") + axis[k] + " = " + fmt(size[k]) +
                           " must exceed 2 * rounding radius = " + fmt(2 * r));
  // Core half extents; vertex index i = bx + 2 by + 4 bz (bit set = + side).
  const Vec3 h = 0.5 * size - Vec3::Constant(r);
  std::vector<Vec3> v(8);
  for (int i = 0; i < 8; ++i)
    v[static_cast<std::size_t>(i)] =
        Vec3((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  // Faces -x, +x, -y, +y, -z, +z, counter-clockwise seen from outside.
  const std::vector<std::vector<int>> faces = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                               {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  return build_polyhedron("make_box", "box", v, faces, r);
}

Shape make_convex_polyhedron(const std::vector<Vec3>& vertices,
                             const std::vector<std::vector<int>>& faces, double rounding_radius) {
  return build_polyhedron("make_convex_polyhedron", "polyhedron", vertices, faces,
                          rounding_radius);
}

Shape make_shell_sector(const ShellGeometry& g) {
  const char* who = "make_shell_sector";
  const double r = g.rounding_radius;
  const double ri = g.inner_radius;
  const double ro = g.outer_radius;
  const double len = g.length;
  if (g.sectors < 3) fail(who, "sectors = " + std::to_string(g.sectors) + " must be >= 3");
  if (!std::isfinite(r) || !(r > 0)) fail(who, "rounding_radius = " + fmt(r) + " must be > 0");
  if (!std::isfinite(ri) || !(ri > 0)) fail(who, "inner_radius = " + fmt(ri) + " must be > 0");
  if (!std::isfinite(ro) || !(ro > ri))
    fail(who, "outer_radius = " + fmt(ro) + " must exceed inner_radius = " + fmt(ri));
  if (!(ro - ri > 2 * r))
    fail(who, "wall thickness outer_radius - inner_radius = " + fmt(ro - ri) +
                  " must exceed 2 * rounding_radius = " + fmt(2 * r));
  if (!std::isfinite(len) || !(len > 2 * r))
    fail(who, "length = " + fmt(len) + " must exceed 2 * rounding_radius = " + fmt(2 * r));
  const double half = std::numbers::pi / g.sectors;  // half sector angle (rad)
  const double rho_i = ri + r;                        // inner core circle (m)
  const double rho_o = ro - r;                        // outer core circle (m)
  // A point at radius rho, offset by r inside the cut plane at angle +half, has polar
  // angle half - asin(r / rho). The inner points must keep a positive angular width.
  const double phi_i = half - std::asin(r / rho_i);
  const double phi_o = half - std::asin(r / rho_o);
  if (!(phi_i > 0))
    fail(who, "inner core points cross: asin(r / (inner_radius + r)) = " +
                  fmt(std::asin(r / rho_i)) + " rad must be < pi / sectors = " + fmt(half) +
                  " rad (too many sectors or too large a rounding radius)");
  const double hz = 0.5 * len - r;
  // Cross-section points A (inner, -phi), B (inner, +phi), C (outer, +phi),
  // D (outer, -phi); indices 0..3 at z = -hz, 4..7 at z = +hz.
  const Vec3 xy[4] = {Vec3(rho_i * std::cos(phi_i), -rho_i * std::sin(phi_i), 0),
                      Vec3(rho_i * std::cos(phi_i), rho_i * std::sin(phi_i), 0),
                      Vec3(rho_o * std::cos(phi_o), rho_o * std::sin(phi_o), 0),
                      Vec3(rho_o * std::cos(phi_o), -rho_o * std::sin(phi_o), 0)};
  std::vector<Vec3> v;
  for (int k = 0; k < 4; ++k) v.push_back(xy[k] + Vec3(0, 0, -hz));
  for (int k = 0; k < 4; ++k) v.push_back(xy[k] + Vec3(0, 0, hz));
  // Faces (CCW from outside): inner (towards the axis, -x), outer (+x), cut plane
  // at +pi/N (+y side), cut plane at -pi/N, end caps z = -hz and z = +hz.
  const std::vector<std::vector<int>> faces = {{0, 4, 5, 1}, {3, 2, 6, 7}, {1, 5, 6, 2},
                                               {0, 3, 7, 4}, {0, 1, 2, 3}, {4, 7, 6, 5}};
  return build_polyhedron(who, "shell_sector", v, faces, r);
}

}  // namespace tube
