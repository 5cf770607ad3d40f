// The scene of the checkpoint tests (core_checkpoint_test.cpp, scene_checkpoint_test.cpp):
// small, but with every kind of state a checkpoint must carry. On a frictional
// floor: a box with a sphere resting on it, a second sphere sliding into that
// box, a box squeezed by a moving wall against a held block, a tilted box
// rocking onto its face, a sphere rolling, and a free bonded pair sliding and
// spinning (its bonds carry mode-II springs);
// away from them two driven pairs are pulled apart: the weak one breaks at
// step ~75, the strong one at step ~5300. Vertex-face and wall contacts with
// tangential history, list rebuilds and breaks on both sides of the tests'
// checkpoints. Gravity, friction 0.3, normal damping 0.1, numerical damping
// 0.1, dt = 0.4 x the stability estimate.
#pragma once

#include <memory>

#include "physics_util.hpp"

namespace tube::phys {

struct CheckpointSceneOptions {
  bool drop_last_body = false;  // one body fewer: a world of another structure
  double density = 2000;        // kg/m^3; another value: same counts, other masses
};

inline constexpr double kPull = 0.05;  // m/s, the driven pairs

inline std::unique_ptr<TestWorld> make_checkpoint_scene(const CheckpointSceneOptions& o = {}) {
  WorldSettings s;  // paper defaults: k_n = k_t = k_I = k_II = 5.5e6
  s.friction = 0.3;
  s.wall_friction = 0.3;
  s.normal_damping = 0.1;
  s.numerical_damping = 0.1;
  s.gravity = Vec3(0, 0, -9.81);
  auto w = std::make_unique<TestWorld>(s);
  World& W = *w;
  const int sphere = W.add_shape(make_sphere(0.004));
  const int box = W.add_shape(make_box(Vec3(0.010, 0.008, 0.006), 0.001));
  const int cube = W.add_shape(make_box(Vec3::Constant(0.01), 0.001));
  const double rho = o.density;
  auto tilt = [](double angle, const Vec3& axis) {
    return Quat(Eigen::AngleAxisd(angle, axis.normalized()));
  };

  // Resting bodies start exactly touching their supports (the equilibrium
  // overlap under gravity is ~1e-9 m), so their contacts hold from step 1.
  W.add_wall(plane_wall("floor", Vec3::Zero(), Vec3::UnitZ()));
  // The moving wall squeezes box 3 against a held block (body 4), sideways too.
  Wall pusher = plane_wall("pusher", Vec3(-0.025, 0, 0), Vec3::UnitX());
  pusher.velocity = Vec3(0.002, 0.002, 0);
  W.add_wall(pusher);

  add_free_body(W, box, rho, Vec3(0, 0, 0.003));
  add_free_body(W, sphere, rho, Vec3(0.002, 0.001, 0.006 + 0.004));             // resting on box 0
  add_free_body(W, sphere, rho, Vec3(0.0093, 0.001, 0.004), Vec3(-0.3, 0, 0));  // slides into box 0
  add_free_body(W, box, rho, Vec3(-0.02, -0.05, 0.003));
  W.add_body(cube, rho, Vec3(-0.01, -0.05, 0.005), Quat::Identity(), Vec3::Zero(), Vec3::Zero(),
             true);
  add_free_body(W, box, rho, Vec3(0, -0.02, 0.0041), Vec3::Zero(), Vec3(3, 0, 0),
                tilt(0.3, Vec3(1, 0, 0)));  // rocks onto its face
  // A free bonded pair (strong: stays intact), sliding and spinning.
  const int p0 = add_free_body(W, cube, rho, Vec3(0, 0.02, 0.005), Vec3(0.2, 0, 0), Vec3(0, 0, 3));
  const int p1 =
      add_free_body(W, cube, rho, Vec3(0.01, 0.02, 0.005), Vec3(0.2, 0, 0), Vec3(0, 0, 3));
  W.add_interface(p0, p1, 1e4, 1e4);
  W.set_cluster(p0, 0, 0);
  W.set_cluster(p1, 0, 1);

  // Driven pairs pulled apart along x, far from the rest: 4 bonds of k_I each,
  // f_I* = 20 N breaks at 3.6 um of opening, 1500 N at 0.27 mm.
  for (int k = 0; k < 2; ++k) {
    const Vec3 at(0.1, 0.05 * k, 0.05);
    const int h = W.add_body(cube, rho, at, Quat::Identity(), Vec3::Zero(), Vec3::Zero(), true);
    const int d = W.add_body(cube, rho, at + Vec3(0.01, 0, 0), Quat::Identity(), Vec3(kPull, 0, 0),
                             Vec3::Zero(), true);
    W.add_interface(h, d, k == 0 ? 20 : 1500, 400);
  }
  if (!o.drop_last_body)
    add_free_body(W, sphere, rho, Vec3(0.03, -0.02, 0.004), Vec3(-0.3, 0.1, 0));

  W.set_dt(0.4 * W.critical_time_step());
  return w;
}

}  // namespace tube::phys
