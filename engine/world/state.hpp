// The World's body state, written by the integrator (World::step's kicks and
// drift) and by nothing else but set_velocity and the rigid groups' placement
// of their members; and the per-step scratch derived from it. Saved in
// checkpoints by their own serialisers (world/checkpoint.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "collision/contact_kernels.hpp"
#include "core/types.hpp"

namespace tube {

struct BodyState {
  std::int64_t step = 0;
  double time = 0;          // s
  std::vector<Vec3> x;      // centre of mass (m)
  std::vector<Quat> q;      // body (principal) frame -> world
  std::vector<Vec3> v;      // m/s
  std::vector<Vec3> L;      // angular momentum about the centre of mass (kg m^2/s)
  std::vector<Vec3> omega;  // angular velocity (rad/s), derived from L and q
};

// Written by the stages of one step from the state, read by the later stages.
struct StepScratch {
  // World features of every core, from the poses (the drift stage).
  std::vector<Vec3> wv;       // vertex positions (m)
  std::vector<EdgeWorld> ew;  // start and vector v1 - v0 (collision/contact_kernels.hpp)
  std::vector<FaceWorld> fw;  // outward unit normal, plane offset (m)
  // Resultants (the sum stage), read by the next half kick.
  std::vector<Vec3> force;    // total force incl. gravity and damping (N)
  std::vector<Vec3> torque;   // total torque (N m)
  std::vector<Vec3> fc, tc;   // contact-only resultants (N, N m)
  bool forces_ready = false;  // force/torque belong to the current state
  // Per free body: q.toRotationMatrix() after this step's drift, computed once
  // there and read again by the second half kick (q does not change in
  // between). Not valid outside step(), not saved.
  std::vector<Mat3> drift_R;
};

}  // namespace tube
