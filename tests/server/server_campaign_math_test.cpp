// The campaign statistics on their own (server/campaign_math.hpp): the moments of a
// sample and the resampling of a curve on a grid, against values worked out by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "campaign_math.hpp"

using tube::server::describe;
using tube::server::resample;

TEST(server_campaign_math, DescribeGivesTheSampleStandardDeviation) {
  // 2, 4, 4, 4, 5, 5, 7, 9: mean 5, squared deviations 32, sample variance 32/7.
  const auto d = describe({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_EQ(d["count"], 8);
  EXPECT_DOUBLE_EQ(d["mean"].get<double>(), 5.0);
  EXPECT_DOUBLE_EQ(d["std"].get<double>(), std::sqrt(32.0 / 7.0));
  EXPECT_EQ(d["min"], 2.0);
  EXPECT_EQ(d["max"], 9.0);
}

TEST(server_campaign_math, DescribeSkipsNonFiniteValuesAndHasNoSpreadForOne) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto one = describe({nan, 3.5, std::numeric_limits<double>::infinity()});
  EXPECT_EQ(one["count"], 1);
  EXPECT_EQ(one["mean"], 3.5);
  EXPECT_TRUE(one["std"].is_null());
  const auto none = describe({});
  EXPECT_EQ(none["count"], 0);
  EXPECT_TRUE(none["mean"].is_null());
  EXPECT_TRUE(none["min"].is_null());
  // Far from zero: the two-pass variance keeps its digits (one pass would lose them).
  const auto far = describe({1e9 + 1, 1e9 + 2, 1e9 + 3});
  EXPECT_DOUBLE_EQ(far["std"].get<double>(), 1.0);
}

TEST(server_campaign_math, ResampleInterpolatesAndNeverExtrapolates) {
  // y = 2x + 1 on x in [1, 3]; the grid goes beyond on both sides.
  const auto v = resample({1, 2, 3}, {3, 5, 7}, {0, 1, 1.5, 2, 2.75, 3, 4});
  ASSERT_EQ(v.size(), 7u);
  EXPECT_FALSE(v[0].has_value());
  EXPECT_DOUBLE_EQ(*v[1], 3);
  EXPECT_DOUBLE_EQ(*v[2], 4);
  EXPECT_DOUBLE_EQ(*v[3], 5);
  EXPECT_DOUBLE_EQ(*v[4], 6.5);
  EXPECT_DOUBLE_EQ(*v[5], 7);
  EXPECT_FALSE(v[6].has_value());
}

TEST(server_campaign_math, ResampleSkipsMissingValuesAndRowsWhereXGoesBack) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // The row at x = 1.5 (after 2) and the one with no y are skipped: the curve is
  // (0, 0), (2, 4), (4, 8).
  const auto v = resample({0, 1, 2, 1.5, 4}, {0, nan, 4, 100, 8}, {1, 1.75, 3});
  EXPECT_DOUBLE_EQ(*v[0], 2);
  EXPECT_DOUBLE_EQ(*v[1], 3.5);
  EXPECT_DOUBLE_EQ(*v[2], 6);
  EXPECT_TRUE(resample({}, {}, {0, 1})[0] == std::nullopt);
}
