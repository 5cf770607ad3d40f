// Determinism (STYLE.md 7-8): the same scene stepped with 1 and with 2 OpenMP
// threads must give the same bits, and two runs with 2 threads must too. The
// World writes per-contact results into their own slots and sums them per body
// in a fixed order, and the neighbour list is concatenated in block order, so
// nothing depends on the thread count or on scheduling.
//
// Scene: 300 bodies (spheres and rounded boxes of a few sizes) on a jittered grid
// (std::mt19937_64, fixed seed) inside a box of 6 plane walls, converging on the
// centre with random velocities and spins on top, gravity, friction, normal and
// numerical damping, dt = 0.8 x the stability estimate: body-body contacts of all
// kinds, wall contacts, sliding, damping and ~300 list rebuilds all happen within
// the 600 steps compared (state hash after every 50 steps; ~90 active contacts
// at the end).
#include <gtest/gtest.h>

#include <omp.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "physics_util.hpp"

namespace tube {
namespace {

using phys::TestWorld;

std::unique_ptr<TestWorld> make_scene() {
  WorldSettings s;  // paper defaults: k_n = k_t = 5.5e6, mu = 0.3
  s.gravity = Vec3(0, 0, -9.81);
  s.normal_damping = 0.2;
  s.numerical_damping = 0.1;
  s.dt = 1e-6;  // replaced by half the stability estimate below
  // Every loop parallel, however small, so both thread counts really split the
  // work (by default loops under 256 items run on one thread).
  s.parallel_min = 1;
  auto w = std::make_unique<TestWorld>(s);
  const int shapes[4] = {w->add_shape(make_sphere(0.004)), w->add_shape(make_sphere(0.0055)),
                         w->add_shape(make_box(Vec3(0.010, 0.008, 0.006), 0.001)),
                         w->add_shape(make_box(Vec3(0.012, 0.006, 0.006), 0.0008))};
  const int nx = 6, ny = 6, nz = 9;  // 324 sites, 300 bodies
  const double pitch = 0.0145;       // bounding radii <= 0.0069: gaps >= 0.7 mm before jitter
  const Vec3 lo(-0.5 * (nx - 1) * pitch, -0.5 * (ny - 1) * pitch, 0.012);
  const Vec3 centre = lo + 0.5 * pitch * Vec3(nx - 1, ny - 1, nz - 1);
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(-1, 1);
  int n = 0;
  for (int k = 0; k < nz && n < 300; ++k)
    for (int j = 0; j < ny && n < 300; ++j)
      for (int i = 0; i < nx && n < 300; ++i, ++n) {
        const Vec3 x = lo + pitch * Vec3(i, j, k) + 0.0002 * Vec3(u(rng), u(rng), u(rng));
        const Quat q = Quat(Eigen::AngleAxisd(3.0 * u(rng), Vec3(u(rng), u(rng), 1).normalized()));
        // Converging on the centre (neighbours close at ~4 m/s) plus a random part.
        const Vec3 v = -300.0 * (x - centre) + 2.0 * Vec3(u(rng), u(rng), u(rng));
        const Vec3 om = 500.0 * Vec3(u(rng), u(rng), u(rng));
        w->add_body(shapes[n % 4], 2000, x, q, v, om, false);
      }
  const double hx = -lo.x() + 0.008, hy = -lo.y() + 0.008;
  w->add_wall(phys::plane_wall("floor", Vec3(0, 0, lo.z() - 0.008), Vec3::UnitZ()));
  w->add_wall(phys::plane_wall("top", Vec3(0, 0, lo.z() + (nz - 1) * pitch + 0.008),
                               -Vec3::UnitZ()));
  w->add_wall(phys::plane_wall("xmin", Vec3(-hx, 0, 0), Vec3::UnitX()));
  w->add_wall(phys::plane_wall("xmax", Vec3(hx, 0, 0), -Vec3::UnitX()));
  w->add_wall(phys::plane_wall("ymin", Vec3(0, -hy, 0), Vec3::UnitY()));
  w->add_wall(phys::plane_wall("ymax", Vec3(0, hy, 0), -Vec3::UnitY()));
  w->set_dt(0.8 * w->critical_time_step());
  return w;
}

// The three runs are done one after the other (not interleaved): switching a
// process between 1 and 2 threads leaves libgomp's idle worker spinning while the
// 1-thread run computes, which on a loaded 2-core machine slows it ~50x.
struct Trace {
  std::vector<std::uint64_t> hash;        // after every block of 50 steps
  std::vector<std::int64_t> active, rebuilds;
  std::int64_t max_active = 0;
  std::uint64_t final_hash = 0;
  Diagnostics diag;
};

constexpr int kBlocks = 12;  // 12 x 50 = 600 steps

Trace run_with_threads(int threads) {
  omp_set_num_threads(threads);
  EXPECT_EQ(omp_get_max_threads(), threads);
  auto w = make_scene();
  EXPECT_TRUE(w->initial_overlaps(0).empty());
  EXPECT_EQ(w->body_count(), 300);
  Trace t;
  const auto t0 = std::chrono::steady_clock::now();
  t.hash.push_back(w->state_hash());
  for (int block = 1; block <= kBlocks; ++block) {
    for (int k = 0; k < 50; ++k) {
      w->step();
      t.max_active = std::max(t.max_active, w->stats().active_contacts);
    }
    t.hash.push_back(w->state_hash());
    t.active.push_back(w->stats().active_contacts);
    t.rebuilds.push_back(w->stats().rebuilds);
  }
  t.diag = w->diagnostics();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("threads %d: %.2f s, dt %.3e, %d steps, up to %lld active contacts, %lld rebuilds, "
              "hash %016llx\n",
              threads, secs, w->params().dt, 50 * kBlocks, static_cast<long long>(t.max_active),
              static_cast<long long>(w->stats().rebuilds),
              static_cast<unsigned long long>(t.hash.back()));
  return t;
}

using Threads = phys::PhysicsTest;

TEST_F(Threads, SameBitsWithOneAndTwoThreads) {
  const Trace t1 = run_with_threads(1);
  const Trace t2 = run_with_threads(2);
  const Trace t3 = run_with_threads(2);
  ASSERT_EQ(t1.hash.size(), t2.hash.size());
  for (size_t k = 0; k < t1.hash.size(); ++k) {
    EXPECT_EQ(t1.hash[k], t2.hash[k]) << "1 vs 2 threads differ after " << 50 * k << " steps";
    EXPECT_EQ(t2.hash[k], t3.hash[k]) << "two 2-thread runs differ after " << 50 * k << " steps";
  }
  EXPECT_EQ(t1.active, t2.active);
  EXPECT_EQ(t1.rebuilds, t2.rebuilds);
  // The comparison means something only if bodies did interact, and moved.
  EXPECT_GT(t1.max_active, 50);
  EXPECT_GT(t1.rebuilds.back(), 10);
  EXPECT_NE(t1.hash.front(), t1.hash.back());
}

}  // namespace
}  // namespace tube
