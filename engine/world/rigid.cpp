// Rigid groups: several bodies moving as one rigid body (World::add_rigid_group).
//
// The group has the union's mass M, centre of mass X and inertia tensor about X,
// I = sum_b [R_b I_b R_b^T + m_b (|r_b|^2 1 - r_b r_b^T)], r_b = x_b - X (kg m^2),
// diagonalised once: the group integrates like any body (velocity Verlet for X,
// the free-rotation splitting for its orientation), with the resultant
//   F = sum_b (F_b + m_b g),  T = sum_b (T_b + r_b x (F_b + m_b g))
// of its members' contact forces, and Cundall damping applied to F and T. The
// members' states follow: x_b = X + R r_b', q_b = q q_b', v_b = V + w x r_b,
// w_b = w, L_b = R_b I_b R_b^T w, so the sum of their kinetic energies is the
// group's. The members' order fixes every sum, so results do not depend on the
// number of threads.
#include <omp.h>

#include <Eigen/Eigenvalues>
#include <stdexcept>

#include "world/rotation.hpp"
#include "world/world.hpp"

namespace tube {

namespace {
Vec3 damp(const Vec3& f, const Vec3& v, double alpha) {
  Vec3 out = f;
  for (int k = 0; k < 3; ++k)
    out[k] -= alpha * std::abs(f[k]) * (v[k] > 0 ? 1.0 : (v[k] < 0 ? -1.0 : 0.0));
  return out;
}
}  // namespace

int World::add_rigid_group(const std::vector<int>& bodies) {
  if (bodies.empty()) throw std::invalid_argument("add_rigid_group: no bodies");
  for (int b : bodies) {
    if (b < 0 || b >= body_count()) throw std::out_of_range("add_rigid_group: unknown body");
    if (model_.driven[b])
      throw std::invalid_argument("add_rigid_group: a driven body cannot join a group");
    if (group_of_[b] >= 0) throw std::invalid_argument("add_rigid_group: body already in a group");
  }
  const int g = static_cast<int>(gmass_.size());
  double M = 0;
  Vec3 X = Vec3::Zero(), P = Vec3::Zero();
  for (int b : bodies) {
    M += model_.mass[b];
    X += model_.mass[b] * state_.x[b];
    P += model_.mass[b] * state_.v[b];
  }
  X /= M;
  const Vec3 V = P / M;
  Mat3 I = Mat3::Zero();
  Vec3 L = Vec3::Zero();
  for (int b : bodies) {
    const Mat3 R = state_.q[b].toRotationMatrix();
    const Vec3 r = state_.x[b] - X;
    I += R * model_.inertia[b].asDiagonal() * R.transpose() +
         model_.mass[b] * (r.squaredNorm() * Mat3::Identity() - r * r.transpose());
    L += angular_momentum(b) + model_.mass[b] * r.cross(state_.v[b] - V);
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(I);
  Mat3 axes = es.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  const Quat q(axes);
  gmass_.push_back(M);
  ginertia_.push_back(es.eigenvalues());
  gx_.push_back(X);
  gq_.push_back(q.normalized());
  gv_.push_back(V);
  gL_.push_back(L);
  const Mat3 Rg = gq_.back().toRotationMatrix();
  gomega_.push_back(Rg * es.eigenvalues().cwiseInverse().asDiagonal() * (Rg.transpose() * L));
  gforce_.push_back(Vec3::Zero());
  gtorque_.push_back(Vec3::Zero());
  for (int b : bodies) {
    group_of_[b] = g;
    gbody_.push_back(b);
    grel_x_[b] = Rg.transpose() * (state_.x[b] - X);
    grel_q_[b] = (gq_.back().conjugate() * state_.q[b]).normalized();
  }
  gstart_.push_back(static_cast<int>(gbody_.size()));
  place_members(g);
  cache_.x_ref.clear();  // the pairs inside the group leave the contact search
  scratch_.forces_ready = false;
  return g;
}

void World::dissolve_rigid_groups() {
  for (int& g : group_of_) g = -1;
  gstart_.assign(1, 0);
  gbody_.clear();
  for (auto* v : {&ginertia_, &gx_, &gv_, &gL_, &gomega_, &gforce_, &gtorque_}) v->clear();
  gmass_.clear();
  gq_.clear();
  cache_.x_ref.clear();  // their pairs join the contact search again
  scratch_.forces_ready = false;
  omega_b2_ = -1;  // the members' bonds are springs again: their modes count
}

void World::place_members(int g) {
  const Mat3 R = gq_[g].toRotationMatrix();
  const Vec3 w = gomega_[g];
  for (int k = gstart_[g]; k < gstart_[g + 1]; ++k) {
    const int b = gbody_[k];
    state_.x[b] = gx_[g] + R * grel_x_[b];
    state_.q[b] = gq_[g] * grel_q_[b];
    state_.v[b] = gv_[g] + w.cross(state_.x[b] - gx_[g]);
    state_.omega[b] = w;
    const Mat3 Rb = state_.q[b].toRotationMatrix();
    state_.L[b] = Rb * model_.inertia[b].asDiagonal() * (Rb.transpose() * w);
  }
}

void World::drift_groups(double dt, bool listed) {
  const int ng = static_cast<int>(gmass_.size());
  const auto threads = static_cast<size_t>(omp_get_max_threads());
  if (scratch_.group_before.size() < threads) scratch_.group_before.resize(threads);
#pragma omp parallel for schedule(static) if (ng >= settings_.parallel_min / 8)
  for (int g = 0; g < ng; ++g) {
    gv_[g] += (0.5 * dt / gmass_[g]) * gforce_[g];
    gL_[g] += (0.5 * dt) * gtorque_[g];
    gx_[g] += dt * gv_[g];
    gq_[g] = free_rotation(gq_[g], gL_[g], ginertia_[g], dt);
    const Mat3 R = gq_[g].toRotationMatrix();
    gomega_[g] = R * ginertia_[g].cwiseInverse().asDiagonal() * (R.transpose() * gL_[g]);
    // The members' poses before the drift, for their paths (contact sleep).
    std::vector<std::pair<Vec3, Quat>>& before = scratch_.group_before[omp_get_thread_num()].v;
    before.clear();
    for (int k = gstart_[g]; k < gstart_[g + 1]; ++k)
      before.emplace_back(state_.x[gbody_[k]], state_.q[gbody_[k]]);
    place_members(g);
    for (int k = gstart_[g]; k < gstart_[g + 1]; ++k) {
      const int b = gbody_[k];
      cache_.path[b] += step_motion(b, before[k - gstart_[g]].first, before[k - gstart_[g]].second);
      update_body_features(b);
      if (listed) cache_.motion[b] = motion_bound(b);
    }
  }
}

void World::sum_group_forces() {
  const int ng = static_cast<int>(gmass_.size());
  const double alpha = settings_.numerical_damping;
#pragma omp parallel for schedule(static) if (ng >= settings_.parallel_min / 8)
  for (int g = 0; g < ng; ++g) {
    Vec3 F = Vec3::Zero(), T = Vec3::Zero();
    for (int k = gstart_[g]; k < gstart_[g + 1]; ++k) {
      const int b = gbody_[k];
      const Vec3 f = scratch_.fc[b] + model_.mass[b] * settings_.gravity;
      F += f;
      T += scratch_.tc[b] + (state_.x[b] - gx_[g]).cross(f);
    }
    if (alpha > 0) {
      F = damp(F, gv_[g], alpha);
      T = damp(T, gomega_[g], alpha);
    }
    gforce_[g] = F;
    gtorque_[g] = T;
  }
}

void World::kick_groups(double dt) {
  const int ng = static_cast<int>(gmass_.size());
#pragma omp parallel for schedule(static) if (ng >= settings_.parallel_min / 8)
  for (int g = 0; g < ng; ++g) {
    gv_[g] += (0.5 * dt / gmass_[g]) * gforce_[g];
    gL_[g] += (0.5 * dt) * gtorque_[g];
    const Mat3 R = gq_[g].toRotationMatrix();
    gomega_[g] = R * ginertia_[g].cwiseInverse().asDiagonal() * (R.transpose() * gL_[g]);
    place_members(g);  // positions unchanged; velocities follow the kick
  }
}

}  // namespace tube
