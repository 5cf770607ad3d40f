// A triangle surface of every body, for viewers (result.h5 /mesh, result.xdmf).
//
// What is drawn: a polyhedral body (nf > 0) is its convex core with every face
// plane pushed out by the rounding radius r. Each core vertex moves to the point
// where the planes of its faces, so pushed out, meet (exact for a vertex of three
// faces, as every vertex of a shell sector or a box; least squares when more meet,
// and at most kMaxInflation x r from the core vertex for very sharp corners). So
// the drawn faces are the flat parts of the rounded skin, in their true places:
// neighbouring sectors of an intact shell touch on their cut planes, a box is
// drawn at its outer `size`; the rounded edges and corners are drawn sharp (the
// drawing contains the true shape). A body without faces (a sphere) is drawn as an
// icosahedron with its 12 vertices on the sphere of radius r about each core
// vertex. Faces are fan-triangulated from their first vertex and keep the core's
// orientation: counter-clockwise seen from outside.
//
// Points are per body (a body's points are distinct from every other body's), in
// body order; each body's triangles use its own points only. Lengths in m.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/types.hpp"
#include "geometry/shape.hpp"

namespace tube {

// Largest distance of a drawn vertex from its core vertex, in rounding radii.
inline constexpr double kMaxInflation = 5.0;

// The drawn surface of one shape, in its body frame.
struct ShapeSurface {
  std::vector<Vec3> points;                         // (p) body frame, m
  std::vector<std::int32_t> point_vertex;           // (p) core vertex each point is made from
  std::vector<std::array<std::int32_t, 3>> triangles;  // (t) indices into points, CCW from outside
};

// Throws std::invalid_argument for a shape with no vertices, a face of fewer than
// three vertices or a vertex index out of range.
ShapeSurface shape_surface(const Shape& shape);

// The surface of all bodies: body b uses the points [first_point[b], first_point[b+1]).
struct SurfaceMesh {
  std::vector<std::array<std::int32_t, 3>> triangles;  // (T) global point indices
  std::vector<std::int32_t> point_body;                // (P) body of each point
  std::vector<std::int32_t> point_vertex;              // (P) core vertex of its shape
  std::vector<Vec3> body_points;                       // (P) in its body's frame, m
  std::vector<std::int32_t> first_point;               // (N + 1)
};

// body_shape: (N) index into `shapes` per body. Throws std::invalid_argument for an
// index out of range, or when the point count does not fit an int32.
SurfaceMesh build_surface_mesh(std::span<const Shape> shapes, std::span<const int> body_shape);

// World positions (m) and rigid-body velocities v + omega x (R p) (m/s) of the
// mesh points for one state of the N bodies: position (centre of mass, m),
// orientation (body frame -> world), velocity (m/s), angular_velocity (world
// frame, rad/s). Written row-major (P x 3) as float32, the precision viewers need
// (0.1 um at 1 m). Throws std::invalid_argument when the state is not of N bodies.
void place_surface_points(const SurfaceMesh& mesh, std::span<const Vec3> position,
                          std::span<const Quat> orientation, std::span<const Vec3> velocity,
                          std::span<const Vec3> angular_velocity, std::vector<float>* points,
                          std::vector<float>* point_velocity);

}  // namespace tube
