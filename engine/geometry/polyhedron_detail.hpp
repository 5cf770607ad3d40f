// Internal helpers shared by the geometry sources (not part of the module's public
// interface): face normals and the directed-edge map of a closed polyhedral mesh.
#pragma once

#include <cstdint>
#include <map>
#include <utility>
#include <vector>

#include "core/types.hpp"

namespace tube::detail {

// Newell's vector of a polygon: twice its vector area. For a planar polygon listed
// counter-clockwise around n it equals 2 * area * n; it is robust to slightly
// non-planar input and to collinear consecutive vertices. Units: m^2.
inline Vec3 newell_vector(const std::vector<Vec3>& vertices, const std::vector<int>& face) {
  Vec3 s = Vec3::Zero();
  const std::size_t n = face.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3& a = vertices[static_cast<std::size_t>(face[k])];
    const Vec3& b = vertices[static_cast<std::size_t>(face[(k + 1) % n])];
    s += a.cross(b);
  }
  return s;
}

// Where a directed edge a -> b lives: the face that lists a then b, and the
// position of a in that face.
struct HalfEdge {
  int face = -1;
  int pos = -1;
};

using DirectedEdgeKey = std::pair<int, int>;
using HalfEdgeMap = std::map<DirectedEdgeKey, HalfEdge>;

// Map every directed edge (a, b) of every face to its face. Returns false (and
// sets *dup_face / *dup_edge) when one directed edge occurs twice, i.e. the faces
// are not consistently oriented or the mesh is not a 2-manifold.
inline bool build_half_edges(const std::vector<std::vector<int>>& faces, HalfEdgeMap& out,
                             int* dup_face = nullptr, DirectedEdgeKey* dup_edge = nullptr) {
  out.clear();
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const auto& face = faces[f];
    const std::size_t n = face.size();
    for (std::size_t k = 0; k < n; ++k) {
      const DirectedEdgeKey key{face[k], face[(k + 1) % n]};
      const auto [it, inserted] =
          out.emplace(key, HalfEdge{static_cast<int>(f), static_cast<int>(k)});
      if (!inserted) {
        if (dup_face) *dup_face = static_cast<int>(f);
        if (dup_edge) *dup_edge = key;
        return false;
      }
    }
  }
  return true;
}

}  // namespace tube::detail
