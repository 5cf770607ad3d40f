// Stability estimate of the explicit scheme: the contacts' part (the bonds' part
// and the sum are in bonds.cpp).
//
// Velocity Verlet is stable for dt < 2 / omega_max, omega_max the highest natural
// frequency of the linearised system. For a body with contact springs k_c at
// points p_c, Gershgorin's theorem bounds the eigenvalues of M^-1 K of that body's
// block by sum_c k_c (1/m + lambda_c), lambda_c = the rotational mobility at p_c
// (largest eigenvalue of P^T I^-1 P, P = [p_c]_x, computed per shape at
// add_shape). Coupling to an equally mobile neighbour at most doubles it. The
// contacts a body may have at once are taken as one per vertex, at least 6, each
// with the stiffest of k_n and k_t: a conservative bound that holds before any
// contact exists, so a scene can be checked before it runs.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "world/world.hpp"

namespace tube {

double World::contact_omega2() const {
  const double k = std::max(settings_.kn, settings_.kt);
  double w2max = 0;
  for (int b = 0; b < body_count(); ++b) {
    if (driven_[b] || group_of_[b] >= 0) continue;  // groups: below
    const Shape& s = shapes_[shape_[b]];
    const double density = mass_[b] / s.volume;
    const double mobility = 1.0 / mass_[b] + shape_rot_mobility_[shape_[b]] / density;
    const double contacts = std::max<double>(static_cast<double>(s.vertices.size()), 6.0);
    w2max = std::max(w2max, 2.0 * k * contacts * mobility);
  }
  // A rigid group: the same bound with the group's mass and inertia, its lever
  // arms from the group's centre of mass, and every member vertex in contact.
  for (size_t g = 0; g < gmass_.size(); ++g) {
    const Vec3 inv_i = ginertia_[g].cwiseInverse();
    double worst = 0;
    int contacts = 0;
    for (int k = gstart_[g]; k < gstart_[g + 1]; ++k) {
      const int b = gbody_[k];
      const Shape& s = shapes_[shape_[b]];
      contacts += static_cast<int>(s.vertices.size());
      const Mat3 Rrel = grel_q_[b].toRotationMatrix();
      for (const Vec3& v : s.vertices) {
        const Vec3 p = grel_x_[b] + Rrel * v;  // group frame
        const double len = p.norm();
        const Vec3 dir = len > 0 ? Vec3(p / len) : Vec3::UnitX();
        for (const Vec3& arm : {Vec3(dir * (len + s.radius)), Vec3(dir.unitOrthogonal() * (len + s.radius))}) {
          Mat3 P;
          P << 0, -arm.z(), arm.y(), arm.z(), 0, -arm.x(), -arm.y(), arm.x(), 0;
          Eigen::SelfAdjointEigenSolver<Mat3> es(P.transpose() * inv_i.asDiagonal() * P,
                                                 Eigen::EigenvaluesOnly);
          worst = std::max(worst, es.eigenvalues().maxCoeff());
        }
      }
    }
    w2max = std::max(w2max, 2.0 * k * std::max(contacts, 6) * (1.0 / gmass_[g] + worst));
  }
  return w2max;
}

}  // namespace tube
