// Splitting a parallel loop's items into one contiguous range per thread, each
// range sized to what its thread was measured to get through per second. For
// loops whose items are independent (each writes only its own slots), so which
// thread takes an item changes no result: performance only. A contiguous range
// keeps each thread on the items whose data it touched in the previous stage; the
// rate feedback corrects what equal counts cannot see (on the dense sample-6
// state the first thread's contact pairs took 1.7 times as long per evaluated
// contact, and its drift bodies ran faster than the second thread's).
#pragma once

#include <cstdint>
#include <vector>

#include <omp.h>

namespace tube {

struct RateSplit {
  std::vector<double> rate;         // per thread: work per second, smoothed (0: not measured)
  std::vector<int> bounds;          // range t is [bounds[t], bounds[t + 1])
  std::vector<std::int64_t> work;   // the work in range t

  // Ranges of [0, cost.size()) (cost > 0 per item) for `threads` threads.
  void split(const std::vector<std::int32_t>& cost, int threads) {
    const int n = static_cast<int>(cost.size());
    prepare(threads);
    std::int64_t total = 0;
    for (std::int32_t c : cost) total += c;
    double cut = share(0) * static_cast<double>(total);
    int t = 0;
    std::int64_t acc = 0;
    for (int p = 0; p < n; ++p) {
      while (t + 1 < threads && static_cast<double>(acc) >= cut) {
        bounds[++t] = p;
        cut += share(t) * static_cast<double>(total);
      }
      acc += cost[p];
      work[t] += cost[p];
    }
    for (int k = t + 1; k <= threads; ++k) bounds[k] = n;
  }

  // Ranges of n items of equal cost.
  void split_uniform(int n, int threads) {
    prepare(threads);
    double cut = 0;
    for (int t = 0; t < threads; ++t) {
      bounds[t] = static_cast<int>(cut * n + 0.5);
      cut += share(t);
    }
    bounds[threads] = n;
    for (int t = 0; t < threads; ++t) {
      if (bounds[t + 1] < bounds[t]) bounds[t + 1] = bounds[t];
      work[t] = bounds[t + 1] - bounds[t];
    }
  }

  // Thread t took `seconds` for its range: its rate, smoothed over about ten calls.
  void record(int t, double seconds) {
    if (!(seconds > 0) || work[t] <= 0) return;
    const double measured = static_cast<double>(work[t]) / seconds;
    rate[t] = rate[t] > 0 ? 0.9 * rate[t] + 0.1 * measured : measured;
  }

 private:
  std::vector<double> shares;
  void prepare(int threads) {
    if (rate.size() != static_cast<size_t>(threads)) rate.assign(threads, 0.0);
    bounds.assign(threads + 1, 0);
    work.assign(threads, 0);
    shares.resize(threads);
    double sum = 0;
    bool measured = true;
    for (double r : rate) {
      sum += r;
      measured = measured && r > 0;
    }
    for (int t = 0; t < threads; ++t) shares[t] = measured ? rate[t] / sum : 1.0 / threads;
  }
  double share(int t) const { return shares[t]; }
};

// body(i) for i in [0, n), on `threads` threads (1: on the caller), thread t on
// split's range t, each thread's seconds recorded for the next call's split.
template <class Body>
void parallel_ranges(RateSplit& split, int n, int threads, Body&& body) {
  split.split_uniform(n, threads);
#pragma omp parallel num_threads(threads) if (threads > 1)
  {
    const int t = omp_get_thread_num();
    const double start = threads > 1 ? omp_get_wtime() : 0.0;
    for (int i = split.bounds[t]; i < split.bounds[t + 1]; ++i) body(i);
    if (threads > 1) split.record(t, omp_get_wtime() - start);
  }
}

}  // namespace tube
