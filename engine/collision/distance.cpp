// Non-inline part of the feature distance kernels: the kernels themselves are
// inline (distance_inl.hpp) because they run in the innermost loop of the engine.
#include "collision/distance.hpp"

#include <ostream>

namespace tube {

std::ostream& operator<<(std::ostream& os, const FeatureHit& h) {
  return os << "FeatureHit{valid=" << (h.valid ? "true" : "false") << ", pa=(" << h.pa.x() << ", "
            << h.pa.y() << ", " << h.pa.z() << "), pb=(" << h.pb.x() << ", " << h.pb.y() << ", "
            << h.pb.z() << "), dist2=" << h.dist2 << "}";
}

}  // namespace tube
