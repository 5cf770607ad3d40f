// The World's model: what setup writes (World::add_shape, add_body,
// set_cluster) and nothing writes after it, in the spirit of MuJoCo's mjModel.
// It is not saved in checkpoints: the same setup code recreates it, and a
// checkpoint verifies it by its counts and a hash (world/checkpoint.cpp).
#pragma once

#include <array>
#include <vector>

#include "core/types.hpp"
#include "geometry/shape.hpp"

namespace tube {

// A capsule holding a body's core, for the neighbour list's culling (tighter
// than the bounding sphere for elongated bodies such as shell sectors). Body
// frame: the segment from centre - half to centre + half, and the largest
// distance of a core vertex from it (m; the rounding radius not included). A
// one-vertex core (a sphere) has half = 0.
struct CoreCapsule {
  Vec3 centre = Vec3::Zero();
  Vec3 half = Vec3::Zero();
  double core_radius = 0;
};

struct WorldModel {
  std::vector<Shape> shapes;
  // Per shape: the largest rotational mobility at its contact points (1/(kg)),
  // used by the time-step estimate.
  std::vector<double> shape_rot_mobility;
  // Per shape: the capsule holding its core (neighbour-list culling).
  std::vector<CoreCapsule> shape_capsule;

  // Per body (nbody).
  std::vector<int> shape;         // shape index
  std::vector<double> mass;       // kg
  std::vector<double> inv_mass;   // 1/kg (0 for driven bodies)
  std::vector<Vec3> inertia;      // principal moments (kg m^2)
  std::vector<Vec3> inv_inertia;  // 1/(kg m^2) (0 for driven bodies)
  std::vector<std::uint8_t> driven;
  std::vector<double> radius;         // rounding radius r (m)
  std::vector<double> bound;          // bounding radius about the centre of mass (m)
  std::vector<int> voff, eoff, foff;  // first global vertex / edge / face
  std::vector<int> cluster, member;   // cluster and index within it, -1 = none
  int nclusters = 0;

  // The feature topology, global indices over all bodies.
  std::vector<int> vbody;                 // owning body per vertex
  std::vector<int> vnbr_start{0}, vnbr;   // vertex -> neighbour vertices (CSR)
  std::vector<std::array<int, 2>> edge;   // vertex indices per edge
  std::vector<double> ewl2;               // squared edge lengths (m^2)
  std::vector<std::array<int, 2>> eface;  // per edge: the two faces that meet at it
  std::vector<int> fstart, fcount;        // face -> range of fidx
  std::vector<int> fidx;                  // vertex indices of faces
};

}  // namespace tube
