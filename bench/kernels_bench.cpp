// Micro-benchmark of the feature distance kernels (engine/collision/distance.hpp):
// ns per call over 10^7 precomputed random inputs.
//
// Layout, as in the world: features are indices into vertex arrays. Each input
// is an index into a pool of random configurations (2048 quads with 8192 query
// points near them; 4096 segment pairs), ~0.5 MB each, so the pools stay in
// L2 as the live vertex arrays of a step do, and the 10^7 input indices are
// streamed (4 bytes per call). The figure is then the cost of the kernel itself,
// not of DRAM bandwidth: with every input stored separately (160 bytes per
// vertex-face call, 96 per edge-edge call) the loop that merely reads the inputs
// already costs 3-8 ns per call on a shared machine.
//
// The geometry is drawn so that both outcomes of the interior rules are frequent
// (the valid fraction is printed), and the pool entries are visited in random
// order: validity is data-dependent and unpredictable, as in a neighbour list.
// Best of 5 runs, the kernels interleaved so that load bursts on a shared
// machine hit all of them alike; the loop that only reads the same inputs is
// timed too ("inputs loop alone").
//
// Build (bench/CMakeLists.txt links tube_scene; the kernels are header-only, so
// by hand is enough):
//   g++ -std=c++20 -O3 -march=native -ffp-contract=off -I engine
//       -isystem /usr/include/eigen3 bench/kernels_bench.cpp -o kernels_bench
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "collision/distance.hpp"

using namespace tube;

namespace {

constexpr int kCalls = 10'000'000;
constexpr int kReps = 5;
constexpr int kQuads = 2048;
constexpr int kPoints = 8192;
constexpr int kPairs = 4096;

// One run of body(i) for i in [0, kCalls); ns per call.
template <class F>
double time_per_call(const F& body) {
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kCalls; ++i) body(i);
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / kCalls;
}

// Keeps the results alive (no dead-code elimination) with one add per call.
struct Sink {
  double sum = 0;
  long valid = 0;
  void add(const FeatureHit& h) {
    sum += h.dist2;
    valid += h.valid;
  }
};

}  // namespace

int main() {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> U(-1, 1), P(0, 1);

  // Quads: four points of an ellipse at increasing angles, one per quadrant
  // (convex, CCW around the local z), size ~1 m, random orientation, centred in
  // a 20 m box. Query points near a quad: local x, y in [-1.1, 1.1], height in
  // [-0.3, 1]. Vertices of the quads are interleaved in the vertex array (quad f
  // uses verts[f], verts[f + kQuads], ...) so that idx is a real indirection.
  std::vector<Vec3> verts(4 * kQuads), nrm(kQuads), pts(kPoints);
  std::vector<int> idx(4 * kQuads), pface(kPoints);
  std::vector<Mat3> rot(kQuads);
  std::vector<Vec3> centre(kQuads);
  for (int f = 0; f < kQuads; ++f) {
    rot[f] = Eigen::AngleAxisd(std::numbers::pi * U(rng), Vec3(U(rng), U(rng), U(rng)).normalized())
                 .toRotationMatrix();
    centre[f] = Vec3(10 * U(rng), 10 * U(rng), 10 * U(rng));
    const double ax = 0.7 + 0.3 * P(rng), ay = 0.7 + 0.3 * P(rng);
    for (int k = 0; k < 4; ++k) {
      const double ang = (k + 0.2 + 0.6 * P(rng)) * 0.5 * std::numbers::pi;
      idx[4 * f + k] = f + k * kQuads;
      verts[f + k * kQuads] = centre[f] + rot[f] * Vec3(ax * std::cos(ang), ay * std::sin(ang), 0);
    }
    nrm[f] = rot[f].col(2);
  }
  for (int p = 0; p < kPoints; ++p) {
    const int f = static_cast<int>(rng() % kQuads);
    pface[p] = f;
    pts[p] = centre[f] + rot[f] * Vec3(1.1 * U(rng), 1.1 * U(rng), 0.35 + 0.65 * U(rng));
  }

  // Segment pairs: A of length ~1 m anywhere in a 20 m box, B of length ~1 m
  // with its centre within 0.4 m of A's: valid and invalid pairs both common;
  // one pair in 1000 exactly parallel.
  std::vector<std::array<Vec3, 4>> seg(kPairs);
  for (int i = 0; i < kPairs; ++i) {
    const Vec3 c(10 * U(rng), 10 * U(rng), 10 * U(rng)), da(U(rng), U(rng), U(rng));
    const Vec3 cb = c + 0.4 * Vec3(U(rng), U(rng), U(rng));
    const Vec3 db = i % 1000 == 0 ? 0.8 * da : Vec3(U(rng), U(rng), U(rng));
    seg[i] = {c - 0.5 * da, c + 0.5 * da, cb - 0.5 * db, cb + 0.5 * db};
  }

  // The 10^7 inputs: random pool entries.
  std::vector<int> in_pt(kCalls), in_seg(kCalls);
  for (int i = 0; i < kCalls; ++i) {
    in_pt[i] = static_cast<int>(rng() % kPoints);
    in_seg[i] = static_cast<int>(rng() % kPairs);
  }

  double dsum = 0;
  Sink s_vf, s_ee, s_ve;
  constexpr int kCases = 7;
  double best[kCases];
  std::fill(best, best + kCases, 1e300);
  auto keep = [&](int c, double t) { best[c] = std::min(best[c], t); };
  for (int r = 0; r < kReps; ++r) {
    // Each loop is its own template instance, so the kernel is inlined into it.
    keep(0, time_per_call([&](int i) {
           const int p = in_pt[i], f = pface[p];
           s_vf.add(vertex_face_indexed(pts[p], verts.data(), &idx[4 * f], 4, nrm[f]));
         }));
    keep(1, time_per_call([&](int i) {
           const int p = in_pt[i], f = pface[p];
           dsum += pts[p].x() + verts[idx[4 * f]].x() + nrm[f].x();
         }));
    keep(2, time_per_call([&](int i) {
           const auto& g = seg[in_seg[i]];
           s_ee.add(edge_edge(g[0], g[1], g[2], g[3]));
         }));
    keep(3, time_per_call([&](int i) {
           const auto& g = seg[in_seg[i]];
           dsum += g[0].x() + g[1].y() + g[2].x() + g[3].y();
         }));
    keep(4, time_per_call([&](int i) {
           const auto& g = seg[in_seg[i]];
           s_ve.add(vertex_edge(g[0], g[2], g[3]));
         }));
    keep(5, time_per_call([&](int i) {
           const int p = in_pt[i], f = pface[p];
           dsum += point_polygon_dist2(pts[p], verts.data(), &idx[4 * f], 4, nrm[f]);
         }));
    keep(6, time_per_call([&](int i) {
           const auto& g = seg[in_seg[i]];
           dsum += segment_segment_dist2(g[0], g[1], g[2], g[3]);
         }));
  }

  const char* names[kCases] = {"vertex_face_indexed (quad)",
                               "  (face inputs loop alone)",
                               "edge_edge",
                               "  (segment inputs loop alone)",
                               "vertex_edge",
                               "point_polygon_dist2 (quad)",
                               "segment_segment_dist2"};
  const Sink* sinks[kCases] = {&s_vf, nullptr, &s_ee, nullptr, &s_ve, nullptr, nullptr};
  std::printf("tube-dem feature kernels: %d random inputs per run, best of %d runs\n", kCalls,
              kReps);
  for (int c = 0; c < kCases; ++c) {
    std::printf("%-30s %6.2f ns/call", names[c], best[c]);
    if (sinks[c]) {
      std::printf("  (valid %.1f%%)", 100.0 * sinks[c]->valid / (double(kReps) * kCalls));
    }
    std::printf("\n");
  }
  std::printf("(checksum %.6g)\n", s_vf.sum + s_ee.sum + s_ve.sum + dsum);
  return 0;
}
