// Median: odd and even counts (the even one averages the middle pair, whatever the input
// order), duplicates, an empty list, and the caller's values left as they were.
#include "core/stats.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace facecap {
namespace {

TEST(StatsTest, MedianOfOddAndEvenCounts) {
  EXPECT_EQ(Median({7.0}), 7.0);
  EXPECT_EQ(Median({3.0, 1.0, 2.0}), 2.0);
  EXPECT_EQ(Median({4.0, 1.0, 3.0, 2.0}), 2.5);  // the middle pair 2 and 3
  EXPECT_EQ(Median({5.0, 5.0, 1.0, 9.0}), 5.0);
  EXPECT_EQ(Median({-1.0, -1.0}), -1.0);
  EXPECT_TRUE(std::isnan(Median({})));
}

TEST(StatsTest, MedianAgreesWithSortingOnRandomLists) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> value(-100.0, 100.0);
  for (int n = 1; n <= 40; ++n) {
    std::vector<double> values(n);
    for (double& v : values) v = value(rng);
    const std::vector<double> before = values;
    std::vector<double> sorted = values;
    std::sort(sorted.begin(), sorted.end());
    const double expected =
        n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    EXPECT_DOUBLE_EQ(Median(values), expected) << n << " values";
    EXPECT_EQ(values, before);  // taken by value
  }
}

}  // namespace
}  // namespace facecap
