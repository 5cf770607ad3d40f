// result.xdmf: an XDMF 3 description of a result.h5 (XML "light data" whose
// arrays stay in the HDF5 file), so that ParaView (its Xdmf3 Reader S / T and
// the older Xdmf Reader; checked with 5.11) opens the snapshots of a run as a
// time series.
//
//   <Xdmf Version="3.0"><Domain>
//     <Grid Name="surface" GridType="Collection" CollectionType="Temporal">
//       (only when the file has /mesh, the spec's output.mesh)
//       one Uniform grid per time step: <Time Value=t/>, Topology Triangle
//       (/mesh/triangles), Geometry XYZ (<step>/mesh_points), and per point
//       (Center="Node"): body, cluster (/mesh/point_body, point_cluster),
//       fragment, broken, velocity (<step>/mesh_fragment, mesh_broken,
//       mesh_velocity)
//     <Grid Name="centres" ...Temporal>
//       the same time steps: one Polyvertex per body at its centre of mass
//       (<step>/position, connectivity /bodies/index), and per body: cluster,
//       fragment, broken, velocity, angular_velocity (<step>/...), mass, volume
//       (/bodies/...)
//
// The time steps are /snapshots/<n> in order, then /final when it is later than
// the last snapshot (a run without snapshots has /final alone). An attribute whose
// dataset is missing from the file is left out. Every DataItem reads
// `<file>:/path` with the HDF5 file's name only (no folder), so the pair can be
// moved or downloaded together; Dimensions, NumberType and Precision are those of
// the dataset in the file.
#pragma once

#include <string>

namespace tube {

// The XDMF text for the result file at `h5_path`, naming it `heavy_name` in the
// DataItems (a bare file name: no '/', not empty). Reads only metadata
// (attributes, shapes and types). Throws std::runtime_error naming the path when
// the file is not a result file or has no /bodies/index (files of engines older
// than result.xdmf), std::invalid_argument for a bad heavy_name.
std::string result_xdmf(const std::string& h5_path, const std::string& heavy_name);

// Writes result_xdmf(h5_path, <file name of h5_path>) to `xdmf_path`, complete or
// absent (a .tmp renamed into place; io/atomic_file.hpp).
void write_result_xdmf(const std::string& h5_path, const std::string& xdmf_path);

}  // namespace tube
