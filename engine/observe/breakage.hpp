// Breakage of a live world (paper section 3): a cluster is broken once one of its
// interfaces has failed (its 4 bonds break together). The history columns
// bonds_broken_fraction and clusters_broken_fraction, Eq. 3.3's d and the V* of the
// void ratio e* (void_ratios.hpp) all read it from here; a state read back from
// result.h5 is labelled by the same rule in io/fragments.hpp.
#pragma once

#include <cstdint>
#include <vector>

#include "world/world.hpp"

namespace tube {

// (cluster_count()) 1 for a cluster with a broken interface, else 0.
std::vector<std::uint8_t> broken_cluster_flags(const World& w);

// d = N_broken / N over the clusters (0 without clusters).
double clusters_broken_fraction(const World& w);

// Broken bonds / all bonds (0 without bonds).
double bonds_broken_fraction(const World& w);

}  // namespace tube
