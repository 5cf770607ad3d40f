#include "scene/shells.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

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

StrengthSampler::StrengthSampler(const BondSettings& bond, std::uint64_t seed)
    : fI_(bond.fI), fII_(bond.fII), modulus_(bond.weibull_modulus), scale_(0), rng_(seed) {
  if (modulus_ > 0) scale_ = fI_ / std::tgamma(1.0 + 1.0 / modulus_);
}

double StrengthSampler::next_fI() {
  if (!(modulus_ > 0)) return fI_;
  // u in (0, 1) from the top 53 bits; inverse CDF of Weibull(scale, m).
  const double u = (static_cast<double>(rng_() >> 11) + 0.5) * 0x1.0p-53;
  return scale_ * std::pow(-std::log1p(-u), 1.0 / modulus_);
}

std::vector<int> add_shell(World& w, int sector_shape, int sectors, double density,
                           const Vec3& center, const Quat& orientation, const Vec3& velocity,
                           const Vec3& angular_velocity, int cluster, StrengthSampler& strengths) {
  const Shape& sh = w.shape(sector_shape);
  std::vector<int> bodies;
  bodies.reserve(sectors);
  int k = 0;
  for (const Pose& p : shell_sector_poses(sh, sectors, center, orientation)) {
    const Vec3 v = velocity + angular_velocity.cross(p.position - center);
    const int b = w.add_body(sector_shape, density, p.position, p.orientation, v,
                             angular_velocity, false);
    w.set_cluster(b, cluster, k++);
    bodies.push_back(b);
  }
  for (int s = 0; s < sectors; ++s) {
    const int a = bodies[s], b = bodies[(s + 1) % sectors];
    const int f = w.add_interface(a, b, strengths.next_fI(), strengths.fII());
    const int nb = f < 0 ? 0 : w.interfaces()[f].bond1 - w.interfaces()[f].bond0;
    if (nb != 4) {
      throw std::logic_error("shell sectors " + std::to_string(s) + " and " +
                             std::to_string((s + 1) % sectors) + " share " + std::to_string(nb) +
                             " touching vertex pairs instead of 4");
    }
  }
  return bodies;
}

}  // namespace tube
