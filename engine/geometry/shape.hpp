// Spheropolyhedral shapes: a convex polyhedral core swept by a sphere of radius r
// (DESIGN.md section 2). Sub-elements are vertices (spheres), edges (tubes) and
// faces (thick planes). All lengths in m.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/types.hpp"

namespace tube {

// Mass properties of a swept shape per unit density, in the frame the vertices
// were given in.
struct MassProperties {
  double volume = 0;        // m^3
  Vec3 centroid = Vec3::Zero();  // m
  Mat3 inertia = Mat3::Zero();   // inertia tensor about the centroid / density (m^5)
};

struct Shape {
  std::string kind;  // "sphere", "box", "shell_sector", "polyhedron"
  double radius = 0;  // rounding radius r (m)

  // Core geometry in the BODY frame: origin at the centre of mass, axes along the
  // principal axes of inertia.
  std::vector<Vec3> vertices;              // (nv) m
  std::vector<std::array<int, 2>> edges;   // (ne) vertex indices
  std::vector<std::vector<int>> faces;     // (nf) vertex indices, counter-clockwise seen from outside
  std::vector<Vec3> face_normals;          // (nf) outward unit normals, body frame

  // Mass properties per unit density.
  double volume = 0;                        // m^3
  Vec3 principal_inertia = Vec3::Zero();    // principal moments / density (m^5), body frame axes

  // Frame bookkeeping: the user's "local" frame (the frame the shape was described
  // in) relative to the body frame. A point p_local maps to the body frame as
  // p_body = local_to_body * (p_local - centroid_local).
  Vec3 centroid_local = Vec3::Zero();       // m, centre of mass in the local frame
  Quat local_to_body = Quat::Identity();    // rotation local frame -> body frame

  double bounding_radius = 0;  // max_i |vertex_i| + r (m), about the centre of mass
};

// Exact mass properties of a convex polyhedron (vertices + faces, CCW from outside)
// swept by a sphere of radius r: core + face slabs + edge wedges + vertex sectors.
// Deterministic (no sampling). Frame: the one the vertices are given in.
MassProperties swept_mass_properties(const std::vector<Vec3>& vertices,
                                     const std::vector<std::vector<int>>& faces, double r);

// Builders. Each returns a shape in its body frame (see Shape). They throw
// std::invalid_argument with a readable message on impossible input.
Shape make_sphere(double radius);
// Box centred at the origin with edges along the axes; `size` is the OUTER extent
// (rounding included), so the core is size - 2r on each axis.
Shape make_box(const Vec3& size, double rounding_radius);
// General convex polyhedron: faces must be planar, convex, CCW from outside, and the
// whole core convex. Edges are derived from the faces.
Shape make_convex_polyhedron(const std::vector<Vec3>& vertices,
                             const std::vector<std::vector<int>>& faces, double rounding_radius);

// Geometry of a tube-shaped shell (DESIGN.md section 2). Defaults reproduce the paper.
struct ShellGeometry {
  double outer_radius = 8.5e-3;    // R_ext (m)
  double inner_radius = 6.1e-3;    // R_int, hole radius (m)
  double length = 17e-3;           // L (m)
  int sectors = 12;                // number of sectors
  double rounding_radius = 0.5e-3; // r (m)
};

// One sector of a shell, in the shell's frame rotated so that the sector spans the
// angles [-pi/sectors, +pi/sectors] about +x, axis along z, before being moved to
// its centre of mass (see Shape frame bookkeeping). Core vertices lie on the
// circles R_int + r and R_ext - r, offset by r from the two radial cut planes, at
// z = +-(L/2 - r), so neighbouring sector skins touch on the cut planes.
Shape make_shell_sector(const ShellGeometry& g);

}  // namespace tube
