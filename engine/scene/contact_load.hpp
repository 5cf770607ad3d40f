// What carries the load of a world's current state: its active contacts by
// closest-feature kind, their overlaps, how many sub-element contacts each
// touching body pair has, contacts inside one shell (fragments of a broken
// cluster) against contacts between shells, the walls, and the intact bonds.
// `dem inspect` prints it for a run's checkpoint.
#pragma once

#include <nlohmann/json.hpp>

#include "world/world.hpp"

namespace tube {

nlohmann::json contact_load_report(const World& w);

}  // namespace tube
