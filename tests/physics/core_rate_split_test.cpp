// RateSplit (world/rate_split.hpp): the ranges cover every item once, in order;
// equal rates give equal work within one item's cost, measured rates give work in
// their proportion, and a thread measured faster gets more at the next split.
#include <gtest/gtest.h>

#include <numeric>
#include <random>

#include "world/rate_split.hpp"

namespace tube {
namespace {

void expect_cover(const RateSplit& s, int n, int threads) {
  ASSERT_EQ(static_cast<int>(s.bounds.size()), threads + 1);
  EXPECT_EQ(s.bounds.front(), 0);
  EXPECT_EQ(s.bounds.back(), n);
  for (int t = 0; t < threads; ++t) EXPECT_LE(s.bounds[t], s.bounds[t + 1]);
}

TEST(RateSplit, EqualRatesGiveEqualWorkAndCoverEveryItem) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> c(1, 40);
  std::vector<std::int32_t> cost(5000);
  for (auto& x : cost) x = c(rng);
  const std::int64_t total = std::accumulate(cost.begin(), cost.end(), std::int64_t{0});
  for (int threads : {1, 2, 3, 8}) {
    RateSplit s;
    s.split(cost, threads);
    expect_cover(s, 5000, threads);
    std::int64_t sum = 0;
    for (int t = 0; t < threads; ++t) {
      std::int64_t w = 0;
      for (int p = s.bounds[t]; p < s.bounds[t + 1]; ++p) w += cost[p];
      EXPECT_EQ(w, s.work[t]);
      EXPECT_NEAR(static_cast<double>(w), static_cast<double>(total) / threads, 40.0 * 2);
      sum += w;
    }
    EXPECT_EQ(sum, total);
  }
}

TEST(RateSplit, MeasuredRatesMoveTheWorkToTheFasterThread) {
  std::vector<std::int32_t> cost(1000, 1);
  RateSplit s;
  s.split(cost, 2);
  EXPECT_EQ(s.bounds[1], 500);
  // Thread 1 got through its 500 items three times as fast as thread 0.
  s.record(0, 3.0);
  s.record(1, 1.0);
  s.split(cost, 2);
  expect_cover(s, 1000, 2);
  EXPECT_EQ(s.bounds[1], 250);  // shares 1:3
  // Uniform items: the same shares.
  s.split_uniform(1000, 2);
  expect_cover(s, 1000, 2);
  EXPECT_EQ(s.bounds[1], 250);
  EXPECT_EQ(s.work[0] + s.work[1], 1000);
  // A changed thread count starts again from equal shares.
  s.split_uniform(999, 3);
  expect_cover(s, 999, 3);
  EXPECT_EQ(s.bounds[1], 333);
  EXPECT_EQ(s.bounds[2], 666);
  // More threads than items: empty ranges, still a cover.
  s.split(std::vector<std::int32_t>(2, 5), 3);
  expect_cover(s, 2, 3);
}

}  // namespace
}  // namespace tube
