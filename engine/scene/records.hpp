// What a World's state becomes in result.h5 (io/result_file.hpp): the records the
// run loop writes, taken from the World and nothing else. Internal to scene/.
#pragma once

#include <optional>
#include <vector>

#include "io/result_file.hpp"
#include "observe/surface_mesh.hpp"
#include "observe/wall_mesh.hpp"
#include "world/world.hpp"

namespace tube {

// The bodies' and walls' state now (/snapshots/<n>, /final).
Snapshot take_snapshot(const World& w);
// The walls for viewers (result.h5 /walls; observe/wall_mesh.hpp draws them).
std::vector<WallShape> wall_shapes(const World& w);
WallTable wall_table(const World& w, const WallMeshTopology& topo);
// Radius about each body's centre that holds its skin (m), per body.
std::vector<double> body_reach(const World& w);
BodyTable body_table(const World& w);
BondTable bond_table(const World& w);
BondBreak break_record(const World& w, const InterfaceBreak& e);
// The surface mesh of the world's bodies (observe/surface_mesh.hpp).
SurfaceMesh surface_mesh(const World& w);
MeshTable mesh_table(const SurfaceMesh& m, const World& w);
// What a recorded state adds for viewers: fragments and broken clusters from its
// bond states, and the mesh (when there is one) placed at its positions.
void add_derived_fields(Snapshot& s, const BondTable& bonds, const std::optional<SurfaceMesh>& mesh);

}  // namespace tube
