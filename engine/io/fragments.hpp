// Fragments and broken clusters from a recorded bond set (paper section 2.2:
// the radial test counts fragments; section 3: a cluster is "broken" once one of
// its interfaces has failed). Pure functions of plain arrays, so that a state
// read back from result.h5 is labelled exactly as a live World would be.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace tube {

// Fragment label of each of `n` bodies: the connected components of the graph
// whose edges are the intact bonds (body_a[k], body_b[k]) with intact[k] == 1
// (0 = broken; result.h5's bond_state). Labels are dense, 0.., numbered in order
// of each component's lowest body index, so body 0 is in fragment 0 and a body
// without intact bonds is a fragment of its own. The same numbering as
// World::fragment_of(). Throws std::invalid_argument when the three arrays differ
// in length, a body index is outside 0..n-1, or a state is neither 0 nor 1.
std::vector<std::int64_t> fragment_labels(std::size_t n, std::span<const std::int32_t> body_a,
                                          std::span<const std::int32_t> body_b,
                                          std::span<const std::int8_t> intact);

// Per body: 1 when its cluster is broken (some bond between two bodies of that
// cluster is broken), else 0. A body of no cluster (cluster -1) is 1 when a bond
// of its own is broken. cluster: (N) cluster index per body, -1 = none. Throws
// std::invalid_argument as fragment_labels, with n = cluster.size().
std::vector<std::int8_t> broken_flags(std::span<const std::int64_t> cluster,
                                      std::span<const std::int32_t> body_a,
                                      std::span<const std::int32_t> body_b,
                                      std::span<const std::int8_t> intact);

}  // namespace tube
