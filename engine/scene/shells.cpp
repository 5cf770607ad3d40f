#include "scene/shells.hpp"

#include <cmath>

namespace tube {

std::vector<Pose> shell_sector_poses(const Shape& sector, int sectors, const Vec3& center,
                                     const Quat& orientation) {
  std::vector<Pose> out;
  out.reserve(sectors);
  for (int k = 0; k < sectors; ++k) {
    const Quat rk(Eigen::AngleAxisd(2 * M_PI * k / sectors, Vec3::UnitZ()));
    const Quat q = (orientation * rk).normalized();
    out.push_back({center + q * sector.centroid_local, q});
  }
  return out;
}

}  // namespace tube
