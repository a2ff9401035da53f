// SPDX-License-Identifier: GPL-3.0-or-later
// Latent resampling to output frame rates: exact on straight lines and at coinciding frames, accurate on a known
// smooth signal, C1 (no steps, no kinks) between source frames, and frame counts that keep sync.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "synth/resample.h"
#include "portable_random.h"

namespace coverbal::synth {
namespace {

const double kRates[] = {24, 25, 30, 50, 60, 30000.0 / 1001.0, 24000.0 / 1001.0, 12.5};

TEST(SynthResample, StraightLinesAreReproducedAtEveryRate) {
  const int frames = 40;
  Eigen::MatrixXd line(frames, 3);
  for (int t = 0; t < frames; ++t) line.row(t) << 1 + 0.5 * t, -2 * t, 3;
  for (double fps : kRates) {
    const long n = resampled_frame_count(frames, 15, fps);
    const Eigen::MatrixXd out = resample_latent(line, 15, fps, n);
    ASSERT_EQ(out.rows(), n);
    for (long j = 0; j < n; ++j) {
      const double u = std::min(static_cast<double>(j) * 15.0 / fps, frames - 1.0);
      EXPECT_NEAR(out(j, 0), 1 + 0.5 * u, 1e-12) << "fps " << fps << " frame " << j;
      EXPECT_NEAR(out(j, 1), -2 * u, 1e-12) << "fps " << fps << " frame " << j;
      EXPECT_NEAR(out(j, 2), 3, 1e-12);
    }
  }
}

TEST(SynthResample, CoincidingFramesAreExact) {
  std::mt19937_64 rng(3);
  coverbal::testing::normal_distribution<double> normal;
  Eigen::MatrixXd x(30, 4);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  const Eigen::MatrixXd out = resample_latent(x, 15, 60, resampled_frame_count(30, 15, 60));
  ASSERT_EQ(out.rows(), 120);
  for (int t = 0; t < 30; ++t) EXPECT_LE((out.row(4 * t) - x.row(t)).cwiseAbs().maxCoeff(), 1e-14) << "t=" << t;
  // Past the last input frame the path holds.
  for (int j = 4 * 29; j < 120; ++j) EXPECT_LE((out.row(j) - x.row(29)).cwiseAbs().maxCoeff(), 1e-14);
}

// A 0.7 Hz sine sampled at 15 fps (about 21 samples per period), upsampled: Catmull-Rom's error is O(h^3) per
// unit slope; here it must stay below 0.5 % of the amplitude, where sample-and-hold is off by ~15 %.
TEST(SynthResample, KnownSmoothSignalIsAccurate) {
  const double hz = 0.7, fps_in = 15;
  const int frames = 90;
  Eigen::MatrixXd x(frames, 1);
  for (int t = 0; t < frames; ++t) x(t, 0) = std::sin(2 * M_PI * hz * t / fps_in);
  for (double fps : kRates) {
    const long n = resampled_frame_count(frames, fps_in, fps);
    const Eigen::MatrixXd out = resample_latent(x, fps_in, fps, n);
    double worst = 0, worst_hold = 0;
    for (long j = 0; j < n; ++j) {
      const double time = static_cast<double>(j) / fps;
      if (time * fps_in > frames - 2) break;  // ends use extrapolated ghosts
      const double truth = std::sin(2 * M_PI * hz * time);
      worst = std::max(worst, std::abs(out(j, 0) - truth));
      worst_hold = std::max(worst_hold, std::abs(x(static_cast<int>(std::floor(time * fps_in)), 0) - truth));
    }
    EXPECT_LT(worst, 5e-3) << "fps " << fps;
    if (fps > 20) {
      EXPECT_GT(worst_hold, 0.1) << "fps " << fps << ": the comparison is meaningful";
    }
  }
}

// Continuity of value and first derivative across source frames (where spans meet), on random data.
TEST(SynthResample, ValueAndVelocityAreContinuousAtKnots) {
  std::mt19937_64 rng(11);
  coverbal::testing::normal_distribution<double> normal;
  Eigen::MatrixXd x(20, 3);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = normal(rng);
  const double h = 1e-6;
  for (int knot = 1; knot < 19; ++knot) {
    const Eigen::VectorXd left = catmull_rom_at(x, knot - h), mid = catmull_rom_at(x, knot),
                          right = catmull_rom_at(x, knot + h);
    const Eigen::VectorXd left2 = catmull_rom_at(x, knot - 2 * h), right2 = catmull_rom_at(x, knot + 2 * h);
    EXPECT_LE((mid - x.row(knot).transpose()).cwiseAbs().maxCoeff(), 1e-14);
    // One-sided derivatives (second-order differences) from each span agree with the Catmull-Rom tangent.
    const Eigen::VectorXd d_left = (3 * mid - 4 * left + left2) / (2 * h);
    const Eigen::VectorXd d_right = (-3 * mid + 4 * right - right2) / (2 * h);
    const Eigen::VectorXd tangent = 0.5 * (x.row(knot + 1) - x.row(knot - 1)).transpose();
    EXPECT_LE((d_left - tangent).cwiseAbs().maxCoeff(), 1e-4) << "knot " << knot;
    EXPECT_LE((d_right - tangent).cwiseAbs().maxCoeff(), 1e-4) << "knot " << knot;
  }
}

TEST(SynthResample, FrameCountsKeepSync) {
  EXPECT_EQ(resampled_frame_count(150, 15, 60), 600);
  EXPECT_EQ(resampled_frame_count(150, 15, 24), 240);
  EXPECT_EQ(resampled_frame_count(150, 15, 30000.0 / 1001.0), 300);  // 299.7 -> 300
  EXPECT_EQ(resampled_frame_count(1821, 15, 25), 3035);
  EXPECT_EQ(resampled_frame_count(0, 15, 60), 0);
  EXPECT_THROW(resampled_frame_count(10, 0, 60), std::invalid_argument);
  EXPECT_THROW(resample_latent(Eigen::MatrixXd(0, 2), 15, 60, 3), std::invalid_argument);
  EXPECT_EQ(resample_latent(Eigen::MatrixXd(0, 2), 15, 60, 0).rows(), 0);
}

TEST(SynthResample, TimeWarpKeepsEndpointsAndLength) {
  Eigen::MatrixXd clip(10, 2);
  for (int t = 0; t < 10; ++t) clip.row(t) << t * t, std::cos(t);
  for (long n : {1L, 2L, 7L, 10L, 12L, 23L}) {
    const Eigen::MatrixXd w = time_warp_clip(clip, n);
    ASSERT_EQ(w.rows(), n);
    EXPECT_TRUE(w.row(0) == clip.row(0));
    if (n > 1) {
      EXPECT_TRUE(w.row(n - 1) == clip.row(9));
    }
  }
  // Squeezing 10 frames onto 4 samples the spline at 0, 3, 6, 9: exactly source frames.
  const Eigen::MatrixXd w4 = time_warp_clip(clip, 4);
  for (int j = 0; j < 4; ++j) EXPECT_LE((w4.row(j) - clip.row(3 * j)).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace coverbal::synth
