// Exact mass properties of a spheropolyhedron: a convex polyhedral core P swept by a
// ball of radius r (Minkowski sum P + B_r), DESIGN.md section 2.
//
// Every point of the swept solid outside the core has a unique nearest point on the
// core, which lies inside a face, inside an edge or at a vertex. That splits the
// solid into disjoint pieces whose moments are known in closed form:
//   (a) the core polyhedron                 -> tetrahedra from a reference point;
//   (b) one prism per face: the face extruded by r along its outward normal;
//   (c) one cylindrical wedge per edge: radius r, length = edge length, opening
//       angle alpha = angle between the two face normals (= pi - dihedral angle);
//   (d) one ball sector per vertex: the ball of radius r around the vertex cut by
//       the vertex's normal cone (the cone spanned by the normals of its faces).
// Summing the volumes gives the Steiner formula V = V_core + S r + M r^2 + 4/3 pi r^3
// with S the core area and M = sum_edges length * alpha / 2 (the normal cones of a
// convex polyhedron tile the sphere, so the vertex sectors add up to one ball).
//
// All pieces are accumulated as moments about one reference point o (the mean of
// the vertices, so that coordinates are small and nothing cancels catastrophically):
//   volume  V  = int dV                 (m^3)
//   first   m1 = int (x - o) dV         (m^4)
//   second  S  = int (x - o)(x - o)^T dV (m^5)
// Second-moment tensors (not inertia tensors) are what add and shift simply; the
// inertia about the centroid is I = tr(S_c) Id - S_c at the end. Per unit density.
// No sampling: the result is a deterministic function of the input bits.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "geometry/polyhedron_detail.hpp"
#include "geometry/shape.hpp"

namespace tube {
namespace {

// Moments of a solid about the reference point (see the file comment).
struct Moments {
  double v = 0;               // m^3
  Vec3 m1 = Vec3::Zero();     // m^4
  Mat3 s = Mat3::Zero();      // m^5
};

// a b^T + b a^T
Mat3 sym_outer(const Vec3& a, const Vec3& b) { return a * b.transpose() + b * a.transpose(); }

// (a) Tetrahedron with vertices 0, a, b, c (relative to o). Signed volume
// det[a b c] / 6; first moment V (a + b + c) / 4; second moment
// V/20 (a a^T + b b^T + c c^T + s s^T) with s = a + b + c (exact for a linear
// simplex: int x_i x_j = V/20 (sum_k p_ki p_kj + s_i s_j), the origin contributing 0).
void add_tetra(Moments& m, const Vec3& a, const Vec3& b, const Vec3& c) {
  const double vol = a.dot(b.cross(c)) / 6.0;
  const Vec3 s = a + b + c;
  m.v += vol;
  m.m1 += vol / 4.0 * s;
  m.s += vol / 20.0 *
         (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
}

// (b) Prism of the face polygon (relative coordinates q, CCW around unit normal n)
// extruded by r along n: points p + t n, p in the face, t in [0, r]. With the face's
// surface moments A = int dA, P1 = int p dA, P2 = int p p^T dA:
//   V  = r A
//   m1 = r P1 + r^2/2 A n
//   S  = r P2 + r^2/2 (P1 n^T + n P1^T) + r^3/3 A n n^T.
// Surface moments come from a triangle fan: triangle area A_t, P1 = A_t s/3,
// P2 = A_t/12 (sum q q^T + s s^T), s = sum of its 3 vertices.
void add_face_prism(Moments& m, const std::vector<Vec3>& q, const Vec3& n, double r) {
  double area = 0;
  Vec3 p1 = Vec3::Zero();
  Mat3 p2 = Mat3::Zero();
  for (std::size_t k = 1; k + 1 < q.size(); ++k) {
    const Vec3& a = q[0];
    const Vec3& b = q[k];
    const Vec3& c = q[k + 1];
    const double at = 0.5 * (b - a).cross(c - a).dot(n);
    const Vec3 s = a + b + c;
    area += at;
    p1 += at / 3.0 * s;
    p2 += at / 12.0 *
          (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  m.v += r * area;
  m.m1 += r * p1 + 0.5 * r * r * area * n;
  m.s += r * p2 + 0.5 * r * r * sym_outer(p1, n) + r * r * r / 3.0 * area * (n * n.transpose());
}

// (c) Cylindrical wedge along the edge qa -> qa + len e (relative coordinates),
// between the unit face normals n1, n2 (both perpendicular to e). Parametrisation
// x = qa + s e + t u(theta), s in [0, len], t in [0, r], theta in [0, alpha],
// u(theta) = cos(theta) n1 + sin(theta) w, w the unit vector perpendicular to n1
// in the plane (n1, n2) on the side of n2; dV = t dt dtheta ds. Then
//   V  = len alpha r^2 / 2
//   m1 = alpha r^2/2 Q1 + len r^3/3 U1
//   S  = alpha r^2/2 Q2 + r^3/3 (Q1 U1^T + U1 Q1^T) + len r^4/4 U2
// with Q1 = int q ds, Q2 = int q q^T ds along the edge, U1 = int u dtheta,
// U2 = int u u^T dtheta over the opening angle.
void add_edge_wedge(Moments& m, const Vec3& qa, const Vec3& qb, const Vec3& n1, const Vec3& n2,
                    double r) {
  const Vec3 cr = n1.cross(n2);
  const double sn = cr.norm();
  if (!(sn > 0)) return;  // coplanar faces: zero opening angle, no wedge
  const double alpha = std::atan2(sn, n1.dot(n2));
  const Vec3 w = (n2 - n1.dot(n2) * n1).normalized();
  const Vec3 d = qb - qa;
  const double len = d.norm();
  if (!(len > 0)) return;
  const Vec3 e = d / len;

  const double ca = std::cos(alpha);
  const double sa = std::sin(alpha);
  const double s2a = std::sin(2.0 * alpha);
  const Vec3 u1 = sa * n1 + (1.0 - ca) * w;
  const Mat3 u2 = (alpha / 2.0 + s2a / 4.0) * (n1 * n1.transpose()) +
                  (alpha / 2.0 - s2a / 4.0) * (w * w.transpose()) +
                  (sa * sa / 2.0) * sym_outer(n1, w);
  const Vec3 q1 = len * qa + 0.5 * len * len * e;
  const Mat3 q2 = len * (qa * qa.transpose()) + 0.5 * len * len * sym_outer(qa, e) +
                  len * len * len / 3.0 * (e * e.transpose());

  const double r2 = r * r;
  const double r3 = r2 * r;
  m.v += len * alpha * r2 / 2.0;
  m.m1 += alpha * r2 / 2.0 * q1 + len * r3 / 3.0 * u1;
  m.s += alpha * r2 / 2.0 * q2 + r3 / 3.0 * sym_outer(q1, u1) + len * r3 * r / 4.0 * u2;
}

// Integrals over a convex spherical polygon (unit vectors, CCW seen from outside
// the sphere, i.e. around the polygon's interior): solid angle Omega = int dOmega,
// first moment int u dOmega, second moment int u u^T dOmega. Exact (closed form):
//  * Omega: fan of spherical triangles (a, b, c), each
//    2 atan2(a.(b x c), 1 + a.b + b.c + c.a) (Van Oosterom & Strackee 1983).
//  * Apply the divergence theorem to the ball sector K (cone over the polygon, cut
//    at radius 1). Its boundary is the spherical cap (outward normal u) plus one
//    flat circular sector per polygon edge (arc a -> b of angle theta, lying in the
//    plane through 0 with inward unit normal k = a x b / |a x b|).
//    - int_boundary n dA = 0 gives  int u dOmega = sum_edges theta/2 k.
//    - int_boundary x_i n_j dA = delta_ij vol(K) = delta_ij Omega/3; on a flat
//      sector int x dA = 1/3 c with c = int_0^theta u(phi) dphi
//      = sin(theta) a + (1 - cos(theta)) p, p = k x a, so
//      int u u^T dOmega = Omega/3 Id + 1/3 sum_edges c k^T.
struct SphericalPolygonMoments {
  double omega = 0;        // sr
  Vec3 first = Vec3::Zero();
  Mat3 second = Mat3::Zero();
};

SphericalPolygonMoments spherical_polygon_moments(const std::vector<Vec3>& u) {
  SphericalPolygonMoments out;
  const std::size_t n = u.size();
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const Vec3& a = u[0];
    const Vec3& b = u[k];
    const Vec3& c = u[k + 1];
    out.omega += 2.0 * std::atan2(a.dot(b.cross(c)), 1.0 + a.dot(b) + b.dot(c) + c.dot(a));
  }
  Mat3 edge_sum = Mat3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& a = u[k];
    const Vec3& b = u[(k + 1) % n];
    const Vec3 cr = a.cross(b);
    const double sn = cr.norm();
    if (!(sn > 0)) continue;  // repeated normal (coplanar neighbour faces): empty arc
    const double theta = std::atan2(sn, a.dot(b));
    const Vec3 kk = cr / sn;
    const Vec3 p = kk.cross(a);
    const Vec3 c = std::sin(theta) * a + (1.0 - std::cos(theta)) * p;
    out.first += theta / 2.0 * kk;
    edge_sum += c * kk.transpose();
  }
  out.second = out.omega / 3.0 * Mat3::Identity() + edge_sum / 3.0;
  out.second = 0.5 * (out.second + out.second.transpose()).eval();  // exact value is symmetric
  return out;
}

// (d) Ball sector of radius r around the vertex qv (relative coordinates) over the
// spherical polygon `cone` (its normal cone): about the vertex
//   V = r^3/3 Omega, m1 = r^4/4 int u, S = r^5/5 int u u^T,
// then shifted to the reference point (parallel-axis theorem on S).
void add_vertex_sector(Moments& m, const Vec3& qv, const std::vector<Vec3>& cone, double r) {
  const SphericalPolygonMoments sp = spherical_polygon_moments(cone);
  const double r2 = r * r;
  const double vol = r2 * r / 3.0 * sp.omega;
  const Vec3 m1v = r2 * r2 / 4.0 * sp.first;
  const Mat3 sv = r2 * r2 * r / 5.0 * sp.second;
  m.v += vol;
  m.m1 += vol * qv + m1v;
  m.s += vol * (qv * qv.transpose()) + sym_outer(qv, m1v) + sv;
}

MassProperties finish(const Moments& m, const Vec3& origin) {
  MassProperties out;
  out.volume = m.v;
  const Vec3 d = m.m1 / m.v;  // centroid relative to the reference point
  out.centroid = origin + d;
  Mat3 sc = m.s - m.v * (d * d.transpose());  // second moment about the centroid
  sc = 0.5 * (sc + sc.transpose()).eval();
  out.inertia = sc.trace() * Mat3::Identity() - sc;
  return out;
}

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument("swept_mass_properties: " + what);
}

}  // namespace

MassProperties swept_mass_properties(const std::vector<Vec3>& vertices,
                                     const std::vector<std::vector<int>>& faces, double r) {
  if (!std::isfinite(r) || r < 0) fail("rounding radius must be finite and >= 0");
  if (vertices.empty()) fail("no vertices");

  // A lone vertex swept by r is a ball (the degenerate "sphere" shape).
  if (faces.empty()) {
    if (vertices.size() != 1 || !(r > 0)) fail("need faces (or a single vertex with r > 0)");
    MassProperties out;
    out.volume = 4.0 / 3.0 * std::numbers::pi * r * r * r;
    out.centroid = vertices[0];
    out.inertia = 0.4 * r * r * out.volume * Mat3::Identity();
    return out;
  }

  const int nv = static_cast<int>(vertices.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (faces[f].size() < 3) fail("face " + std::to_string(f) + " has fewer than 3 vertices");
    for (int i : faces[f])
      if (i < 0 || i >= nv) fail("face " + std::to_string(f) + " has an invalid vertex index");
  }

  // Reference point: mean of the vertices.
  Vec3 origin = Vec3::Zero();
  for (const Vec3& v : vertices) origin += v;
  origin /= static_cast<double>(nv);
  std::vector<Vec3> q(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) q[i] = vertices[i] - origin;

  // Outward unit normals (Newell's method, from the relative coordinates).
  std::vector<Vec3> normals(faces.size());
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const Vec3 nw = detail::newell_vector(q, faces[f]);
    if (!(nw.norm() > 0)) fail("face " + std::to_string(f) + " has zero area");
    normals[f] = nw.normalized();
  }

  Moments m;
  std::vector<Vec3> fq;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    // (a) core: fan of tetrahedra (o, q0, qk, qk+1) over this face.
    const auto& face = faces[f];
    for (std::size_t k = 1; k + 1 < face.size(); ++k)
      add_tetra(m, q[static_cast<std::size_t>(face[0])], q[static_cast<std::size_t>(face[k])],
                q[static_cast<std::size_t>(face[k + 1])]);
    // (b) face prism.
    if (r > 0) {
      fq.clear();
      for (int i : face) fq.push_back(q[static_cast<std::size_t>(i)]);
      add_face_prism(m, fq, normals[f], r);
    }
  }

  if (r > 0) {
    detail::HalfEdgeMap he;
    if (!detail::build_half_edges(faces, he))
      fail("faces are not consistently oriented (a directed edge occurs twice)");
    auto twin = [&](int a, int b) -> const detail::HalfEdge& {
      const auto it = he.find({b, a});
      if (it == he.end())
        fail("open mesh: edge (" + std::to_string(a) + ", " + std::to_string(b) +
             ") has only one face");
      return it->second;
    };

    // (c) edge wedges: each undirected edge once (from its a < b direction).
    for (std::size_t f = 0; f < faces.size(); ++f) {
      const auto& face = faces[f];
      for (std::size_t k = 0; k < face.size(); ++k) {
        const int a = face[k];
        const int b = face[(k + 1) % face.size()];
        if (a > b) continue;
        const detail::HalfEdge& g = twin(a, b);
        add_edge_wedge(m, q[static_cast<std::size_t>(a)], q[static_cast<std::size_t>(b)],
                       normals[f], normals[static_cast<std::size_t>(g.face)], r);
      }
    }

    // (d) vertex sectors. Walk the faces around each vertex v: from face f where v
    // is followed by w, the twin edge w -> v lies in the next face g, where v is
    // followed by the next w'. For outward-oriented faces this walk visits the face
    // normals clockwise seen from outside (checked on a cube corner: x, z, y), so the
    // list is reversed to the counter-clockwise order the cone integrals expect.
    std::vector<int> first_face(vertices.size(), -1);
    std::vector<int> first_pos(vertices.size(), -1);
    std::vector<int> degree(vertices.size(), 0);
    for (std::size_t f = 0; f < faces.size(); ++f)
      for (std::size_t k = 0; k < faces[f].size(); ++k) {
        const auto v = static_cast<std::size_t>(faces[f][k]);
        ++degree[v];
        if (first_face[v] < 0) {
          first_face[v] = static_cast<int>(f);
          first_pos[v] = static_cast<int>(k);
        }
      }
    std::vector<Vec3> cone;
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      if (first_face[v] < 0) continue;  // unused vertex: not part of the core surface
      cone.clear();
      int f = first_face[v];
      int pos = first_pos[v];
      do {
        cone.push_back(normals[static_cast<std::size_t>(f)]);
        const auto& face = faces[static_cast<std::size_t>(f)];
        const int w = face[(static_cast<std::size_t>(pos) + 1) % face.size()];
        const detail::HalfEdge& g = twin(static_cast<int>(v), w);  // directed w -> v
        f = g.face;
        pos = static_cast<int>((static_cast<std::size_t>(g.pos) + 1) %
                               faces[static_cast<std::size_t>(f)].size());
        if (static_cast<int>(cone.size()) > degree[v])
          fail("vertex " + std::to_string(v) + " is not a manifold vertex");
      } while (f != first_face[v]);
      if (static_cast<int>(cone.size()) != degree[v])
        fail("vertex " + std::to_string(v) + " is not a manifold vertex");
      std::reverse(cone.begin(), cone.end());
      add_vertex_sector(m, q[v], cone, r);
    }
  }

  if (!(m.v > 0)) fail("non-positive volume (faces oriented inwards?)");
  return finish(m, origin);
}

}  // namespace tube
