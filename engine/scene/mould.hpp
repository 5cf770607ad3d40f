// The mould the paper's samples sit in (section 3.1): a floor "bottom" at z = 0,
// a cylinder "mould" about the z axis, and an upper plate "top" (normal -z). The
// deposition and the oedometer build the same walls in this order. Internal to scene/.
#pragma once

#include "world/world.hpp"

namespace tube {

inline constexpr int kBottom = 0, kMould = 1, kTop = 2;  // wall indices

// The walls "bottom" and "mould" (kBottom, kMould) of a mould of `diameter` (m).
void add_mould(World& w, double diameter);
// The upper plate "top" (kTop, after add_mould), at height z (m). A deposition
// parks it far above the falling shells until it seats them.
void add_top_plate(World& w, double z);
// Top of the packing: the highest point of any body's skin (m).
double packing_top(const World& w);

}  // namespace tube
