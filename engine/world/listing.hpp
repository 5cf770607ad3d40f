// Internal to the World's neighbour list (world/neighbor_list.cpp,
// narrow_phase.cpp, contact_history.cpp): the data handed from one stage of
// World::rebuild_neighbor_list to the next, and two helpers that keep parallel
// loops in serial order. Not part of the World API.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include <omp.h>

#include "world/world.hpp"

namespace tube {

// Which bodies a rebuild lists anew (World::select_relisted).
struct World::Relisting {
  bool full = true;                // every body listed anew
  std::vector<std::uint8_t> anew;  // per body: 1 = listed anew
  std::vector<double> moved;       // per body: m_b, its motion since its reference; 0 when anew (m)
  double mmax = 0;                 // the largest of `moved` (m)
};

// Each body's core capsule (CoreCapsule) in the world frame: segment c0..c1 and
// radius r (core radius + rounding radius).
struct World::Capsules {
  std::vector<Vec3> c0, c1;
  std::vector<double> r;
};

// Body pairs and their contacts in pair order, with the candidate features of
// the vertex contacts and (for a merged list) the contacts' sleep wakes.
struct World::Listing {
  std::vector<BodyPair> pairs;
  std::vector<VertexContact> vc;
  std::vector<EdgeContact> ec;
  std::vector<std::int32_t> cand;
  std::vector<double> vwake, ewake, pwake;
};

namespace listing {

// Identities of contacts, for carrying the tangential history over a rebuild:
// a vertex contact is (vertex, other body), an edge contact (edge, edge).
inline std::uint64_t pack(std::int32_t x, std::int32_t y) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) << 32) |
         static_cast<std::uint32_t>(y);
}

// The number of threads for a loop of n items (1 below parallel_min).
inline int threads_for(int n, int parallel_min) {
  return n < parallel_min ? 1 : std::max(1, std::min(omp_get_max_threads(), n));
}

// Run body(begin, end, out) over [0, n) in contiguous blocks, one per thread, and
// concatenate the per-thread outputs in block order: the result is the same as a
// serial loop's, whatever the number of threads.
template <class T, class F>
std::vector<T> collect_in_order(int n, int parallel_min, F body) {
  const int nt = threads_for(n, parallel_min);
  std::vector<PerThread<std::vector<T>>> parts(nt);  // a cache line each (state.hpp)
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num();
    const int b = static_cast<int>(static_cast<long long>(n) * t / nt);
    const int e = static_cast<int>(static_cast<long long>(n) * (t + 1) / nt);
    body(b, e, parts[t].v);
  }
  size_t total = 0;
  for (auto& p : parts) total += p.v.size();
  std::vector<T> out;
  out.reserve(total);
  for (auto& p : parts) out.insert(out.end(), p.v.begin(), p.v.end());
  return out;
}

// The largest and second largest of the values f(0), ..., f(n - 1) (0 when fewer).
template <class F>
std::pair<double, double> two_largest(int n, F f) {
  double d1 = 0, d2 = 0;
  for (int i = 0; i < n; ++i) {
    const double d = f(i);
    if (d > d1) {
      d2 = d1;
      d1 = d;
    } else if (d > d2) {
      d2 = d;
    }
  }
  return {d1, d2};
}

}  // namespace listing
}  // namespace tube
