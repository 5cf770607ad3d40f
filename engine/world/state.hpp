// The World's body state, written by the integrator (World::step's kicks and
// drift) and by nothing else but set_velocity and the rigid groups' placement
// of their members; and the per-step scratch derived from it. Saved in
// checkpoints by their own serialisers (world/checkpoint.cpp).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "collision/contact_kernels.hpp"
#include "core/types.hpp"
#include "world/rate_split.hpp"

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

// One thread's scratch on a cache line of its own: the threads of a parallel
// loop write their own slot's vector (its size, at every resize or push_back),
// and vectors side by side in one array would share a 64-byte line, which the
// cores would then pass back and forth at every write (false sharing).
template <class T>
struct alignas(64) PerThread {
  T v;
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
  // Per-thread scratch of the contact stage (index omp_get_thread_num()): the
  // closest points of a pair's edge contacts, before they are used.
  struct EdgeGeom {
    bool valid;
    Vec3 pa, pb;
    double d2;
  };
  std::vector<PerThread<std::vector<EdgeGeom>>> edge_geom;
  // How the contact stage and the drift split their items among the threads
  // (world/rate_split.hpp; performance only). pair_cost, per pair of the list
  // built at rebuild pair_cost_list: 1 + the contacts evaluated in it at its
  // last step.
  std::vector<std::int32_t> pair_cost;
  std::int64_t pair_cost_list = -1;
  RateSplit pair_split, drift_split;
  // Per-thread scratch of the rigid groups' drift: the members' poses before it.
  std::vector<PerThread<std::vector<std::pair<Vec3, Quat>>>> group_before;
};

// Scratch of the adaptive step's bound (World::contact_omega2_of, timestep.cpp),
// reused from call to call (it runs after every step); kept clean between calls
// where it says so.
struct SpringSums {
  // Sums of one body's springs in the world frame about its centre of mass:
  // K0 = sum k, P1 = sum k p, J = sum k (|p|^2 I - p p^T).
  // e = sum k rho^2 (the spread of the contact points about the listed features).
  double k0 = 0;
  Vec3 p1 = Vec3::Zero();
  Mat3 j = Mat3::Zero();
  double e = 0;
  void add(double k, const Vec3& p) {
    k0 += k;
    p1 += k * p;
    j += k * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
  }
};
struct BoundScratch {
  std::vector<SpringSums> sums;       // per body and group; all zero between calls (contact_omega2_of)
  std::vector<SpringSums> body_sums;  // per body, refilled at each call (contact_omega2_by_body)
  std::vector<int> touched;           // owners with a spring this call
  std::vector<double> cheap;          // their tier-0 bounds (either function)
  RateSplit split;                    // contact_omega2_by_body's bodies among the threads
};

}  // namespace tube
