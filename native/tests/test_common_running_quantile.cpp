// SPDX-License-Identifier: GPL-3.0-or-later
// RunningQuantile (common/running_quantile.h) against brute force: after every push, each rank, the quantiles and
// the median absolute deviation around several centres equal those of the last `window` values sorted afresh,
// for windows of 1 to 50 on random values with many ties; bad arguments.
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "common/running_quantile.h"
#include "portable_random.h"

using coverbal::RunningQuantile;

namespace {

double brute_mad(std::vector<double> v, double centre) {
  for (double& x : v) x = std::abs(x - centre);
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

TEST(CommonRunningQuantile, MatchesSortingTheWindowAfresh) {
  std::mt19937 rng(11);
  coverbal::testing::uniform_real_distribution<double> u(0.0, 1.0);
  for (size_t window : {size_t{1}, size_t{2}, size_t{3}, size_t{7}, size_t{50}}) {
    RunningQuantile q(window);
    std::vector<double> all;
    for (int i = 0; i < 400; ++i) {
      // Values on a coarse grid, so that ties (and removal of one of several equal values) are common.
      const double v = std::round(u(rng) * 20) / 4 - 2;
      q.push(v);
      all.push_back(v);
      std::vector<double> last(all.end() - static_cast<long>(std::min(window, all.size())), all.end());
      std::sort(last.begin(), last.end());
      ASSERT_EQ(q.size(), last.size());
      for (size_t r = 0; r < last.size(); ++r) ASSERT_EQ(q.rank(r), last[r]) << "window " << window << " push " << i;
      ASSERT_EQ(q.median(), last[last.size() / 2]);
      ASSERT_EQ(q.max(), last.back());
      ASSERT_EQ(q.quantile(0.1), last[last.size() / 10]);
      ASSERT_EQ(q.quantile(0.0), last.front());
      ASSERT_EQ(q.quantile(1.0), last.back());
      for (double centre : {q.median(), -3.0, 0.1, 5.0, last.front()})
        ASSERT_EQ(q.median_abs_deviation(centre), brute_mad(last, centre)) << "centre " << centre;
    }
  }
}

TEST(CommonRunningQuantile, ClearAndBadArguments) {
  RunningQuantile q(3);
  for (double v : {1.0, 2.0, 3.0, 4.0}) q.push(v);
  EXPECT_EQ(q.rank(0), 2.0);
  q.clear();
  EXPECT_TRUE(q.empty());
  q.push(9);
  EXPECT_EQ(q.median(), 9.0);
  EXPECT_THROW(q.push(std::nan("")), std::invalid_argument);
  EXPECT_THROW(RunningQuantile(0), std::invalid_argument);
  RunningQuantile empty(4);
  EXPECT_THROW(empty.median_abs_deviation(0), std::out_of_range);
  EXPECT_THROW(empty.rank(0), std::out_of_range);
}
