// SPDX-License-Identifier: GPL-3.0-or-later
// Beat-level re-timing of a segment: exact DP against brute-force enumeration, known shifts, constraints.
#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "synth/beat_warp.h"
#include "portable_random.h"

using namespace coverbal::synth;

namespace {

Eigen::VectorXd bump(int n, double centre, double width, double base = 0.1, double height = 1.0) {
  Eigen::VectorXd v(n);
  for (int t = 0; t < n; ++t) v(t) = base + height * std::exp(-0.5 * std::pow((t - centre) / width, 2));
  return v;
}

int argmax(const Eigen::VectorXd& v) {
  Eigen::Index i;
  v.maxCoeff(&i);
  return static_cast<int>(i);
}

void expect_valid_map(const std::vector<double>& u, const BeatWarpConfig& c) {
  ASSERT_GE(u.size(), 2u);
  EXPECT_EQ(u.front(), 0.0);
  EXPECT_EQ(u.back(), static_cast<double>(u.size() - 1));
  for (size_t t = 0; t + 1 < u.size(); ++t) {
    EXPECT_GE(u[t + 1] - u[t], 1 - c.max_rate_change - 1e-12) << t;
    EXPECT_LE(u[t + 1] - u[t], 1 + c.max_rate_change + 1e-12) << t;
  }
  for (size_t t = 0; t < u.size(); ++t) EXPECT_LE(std::abs(u[t] - t), c.max_offset_frames + 1e-12) << t;
}

}  // namespace

TEST(BeatWarp, MatchesBruteForceEnumerationOfEveryMap) {
  // Every grid map (steps q - a .. q + a) that starts at 0, ends at n-1 and keeps to the band, enumerated.
  std::mt19937_64 rng(7);
  coverbal::testing::normal_distribution<double> normal;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 5 + trial % 4;
    BeatWarpConfig c;
    c.resolution = 2 + trial % 3;
    c.max_rate_change = 0.5;
    c.max_offset_frames = 1.0 + (trial % 2);
    c.lag_frames = trial % 3;
    c.rate_penalty = 0.05 * (trial % 4);
    Eigen::VectorXd speed(n), drive(n);
    for (int t = 0; t < n; ++t) {
      speed(t) = std::abs(normal(rng));
      drive(t) = 10 * normal(rng);
    }
    const int q = c.resolution, a = static_cast<int>(std::floor(c.max_rate_change * q + 1e-9));
    double best = std::numeric_limits<double>::infinity();
    std::vector<double> u(static_cast<size_t>(n));
    std::function<void(int, long)> enumerate = [&](int t, long k) {
      u[static_cast<size_t>(t)] = static_cast<double>(k) / q;
      if (std::abs(u[static_cast<size_t>(t)] - t) > c.max_offset_frames + 1e-12) return;
      if (t == n - 1) {
        if (k == static_cast<long>(q) * (n - 1)) best = std::min(best, beat_warp_cost(speed, drive, u, c));
        return;
      }
      for (int s = -a; s <= a; ++s) enumerate(t + 1, k + q + s);
    };
    enumerate(0, 0);
    const BeatWarp w = beat_warp(speed, drive, c);
    EXPECT_NEAR(w.cost, best, 1e-9) << "trial " << trial;
    EXPECT_NEAR(beat_warp_cost(speed, drive, w.source_time, c), w.cost, 1e-9) << "trial " << trial;
    EXPECT_LE(w.cost, w.identity_cost + 1e-12);
    expect_valid_map(w.source_time, c);
  }
}

TEST(BeatWarp, MovesASpeedPeakOntoALoudnessPeak) {
  // The segment's wrist speed peaks at frame 20; the speech is loudest at frame 24. With lag 1 the warped
  // speed should peak one frame after the loudness.
  const int n = 60;
  BeatWarpConfig c;
  c.lag_frames = 1;
  const Eigen::VectorXd speed = bump(n, 20, 3), drive = 20 * bump(n, 24, 3);
  const BeatWarp w = beat_warp(speed, drive, c);
  expect_valid_map(w.source_time, c);
  const Eigen::VectorXd warped = apply_time_map(speed, w.source_time);
  EXPECT_NEAR(argmax(warped), 25, 1);
  EXPECT_LT(w.cost, w.identity_cost);
  // The other way round too (the speech comes first: the segment is played faster into its peak).
  const BeatWarp early = beat_warp(speed, 20 * bump(n, 15, 3), c);
  EXPECT_NEAR(argmax(apply_time_map(speed, early.source_time)), 16, 1);
}

TEST(BeatWarp, ShiftsStayWithinTheBoundsWhenTheSpeechIsFarAway) {
  // A loudness peak 20 frames away cannot be reached: whatever the map does, it keeps to the offset bound.
  const int n = 80;
  BeatWarpConfig c;
  c.max_offset_frames = 5;
  c.lag_frames = 0;
  const BeatWarp w = beat_warp(bump(n, 30, 3), 20 * bump(n, 50, 3), c);
  expect_valid_map(w.source_time, c);
  EXPECT_LE(std::abs(argmax(apply_time_map(bump(n, 30, 3), w.source_time)) - 30), 6);
}

TEST(BeatWarp, AFlatDriveLeavesTheSegmentAlone) {
  // A pause (constant loudness) carries no timing: only the rate penalty counts, so the identity wins.
  const int n = 40;
  const BeatWarp w = beat_warp(bump(n, 12, 2) + bump(n, 30, 4), Eigen::VectorXd::Constant(n, -60.0), {});
  for (int t = 0; t < n; ++t) EXPECT_DOUBLE_EQ(w.source_time[static_cast<size_t>(t)], t);
  // Within the drive's sd floor (3 dB) a small wobble barely moves anything either.
  Eigen::VectorXd wobble(n);
  for (int t = 0; t < n; ++t) wobble(t) = -60 + 0.01 * std::sin(t);
  const BeatWarp w2 = beat_warp(bump(n, 12, 2), wobble, {});
  for (int t = 0; t < n; ++t) EXPECT_DOUBLE_EQ(w2.source_time[static_cast<size_t>(t)], t);
}

TEST(BeatWarp, ShortSpansAndNoFreedomGiveTheIdentity) {
  BeatWarpConfig c;
  for (int n : {0, 1, 2}) {
    const BeatWarp w = beat_warp(Eigen::VectorXd::Ones(n), Eigen::VectorXd::Ones(n), c);
    ASSERT_EQ(w.source_time.size(), static_cast<size_t>(n));
    for (int t = 0; t < n; ++t) EXPECT_EQ(w.source_time[static_cast<size_t>(t)], t);
  }
  c.max_rate_change = 0.1;
  c.resolution = 4;  // a = floor(0.4) = 0: no step other than 1
  const BeatWarp w = beat_warp(bump(30, 10, 2), 20 * bump(30, 14, 2), c);
  for (int t = 0; t < 30; ++t) EXPECT_EQ(w.source_time[static_cast<size_t>(t)], t);
}

TEST(BeatWarp, RejectsBadInput) {
  EXPECT_THROW(beat_warp(Eigen::VectorXd::Ones(4), Eigen::VectorXd::Ones(5), {}), std::invalid_argument);
  BeatWarpConfig c;
  c.max_rate_change = 1.0;
  EXPECT_THROW(c.check(), std::invalid_argument);
  c = {};
  c.resolution = 0;
  EXPECT_THROW(c.check(), std::invalid_argument);
  c = {};
  c.drive_sd_floor = 0;
  EXPECT_THROW(c.check(), std::invalid_argument);
}

TEST(ApplyTimeMap, IntegerTimesGiveTheRowsAndFractionsInterpolate) {
  Eigen::MatrixXd path(4, 2);
  path << 0, 0, 1, 10, 2, 20, 3, 30;  // a straight line: Catmull-Rom reproduces it exactly
  const Eigen::MatrixXd out = apply_time_map(path, {0, 0.75, 1.5, 2.25, 3});
  EXPECT_DOUBLE_EQ(out(0, 1), 0);
  EXPECT_NEAR(out(1, 0), 0.75, 1e-12);
  EXPECT_NEAR(out(2, 1), 15, 1e-12);
  EXPECT_NEAR(out(3, 0), 2.25, 1e-12);
  EXPECT_DOUBLE_EQ(out(4, 1), 30);
}
