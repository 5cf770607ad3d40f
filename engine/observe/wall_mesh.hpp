// The walls drawn as triangles, for viewers (result.h5 /walls, result.xdmf, the
// web page's 3-D view). A wall is an infinite plane or cylinder; what is drawn is
// the part a reader needs to see the sample in its mould and between its plates:
//
// - a plane: a disc of kWallSegments segments. When a cylinder wall's axis is
//   parallel to the plane's normal (a plate in a mould), the disc is centred on
//   that axis with 1.1 x its radius; else it is centred under the bodies' bounding
//   box with 0.6 x the box's diagonal as radius (a radial test's plates).
//   Triangles are counter-clockwise seen from the side the plane holds bodies on.
// - a cylinder: an open tube of kWallSegments segments, from the highest plane
//   wall closing it below (normal along its axis, at or under the bodies' top)
//   or else the bodies' lowest point, to the bodies' highest point plus half its
//   radius, but no higher than the lowest plane closing it above (an oedometer's
//   top plate). Triangles face the axis (the side it holds bodies on).
//
// The topology (triangles, each point's wall) depends on the walls' kinds only;
// the points are placed per state, from the walls' positions and the bodies'.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/types.hpp"

namespace tube {

inline constexpr int kWallSegments = 48;

struct WallShape {
  bool cylinder = false;
  Vec3 normal = Vec3::UnitZ();  // plane: unit normal towards the held side
  Vec3 axis = Vec3::UnitZ();    // cylinder: unit axis
  double radius = 0;            // cylinder: m
};

struct WallMeshTopology {
  std::vector<std::array<std::int32_t, 3>> triangles;  // indices into the points
  std::vector<std::int32_t> point_wall;                // (Q) wall of each point
};

WallMeshTopology wall_mesh_topology(const std::vector<WallShape>& walls);

// The Q points (x, y, z row-major, m) of the topology at one state: each wall's
// point (`wall_points`, a plane's point or a cylinder's axis point) and each
// body's centre with its reach (the radius of a sphere about the centre that
// holds the body's skin).
std::vector<float> wall_mesh_points(const std::vector<WallShape>& walls, const std::vector<Vec3>& wall_points,
                                    const std::vector<Vec3>& body_centres, const std::vector<double>& body_reach);

}  // namespace tube
