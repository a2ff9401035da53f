// SPDX-License-Identifier: GPL-3.0-or-later
// The streamed Catmull-Rom (synth/spline_stream.h): where every planned knot came true it is resample_latent() at
// any output rate, each output frame leaves with the first knot at or after it, and where a plan changed after a
// knot left, the output stays C1 across that knot.
#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "synth/resample.h"
#include "synth/spline_stream.h"
#include "portable_random.h"

namespace coverbal::synth {
namespace {

Eigen::MatrixXd random_knots(Eigen::Index count, Eigen::Index dims, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  coverbal::testing::normal_distribution<double> normal;
  Eigen::MatrixXd k(count, dims);
  for (Eigen::Index t = 0; t < count; ++t)
    for (Eigen::Index d = 0; d < dims; ++d) k(t, d) = normal(rng);
  return k;
}

TEST(SynthSplineStream, WhenEveryPlanComesTrueItIsTheOfflineResampling) {
  const Eigen::MatrixXd knots = random_knots(60, 3, 1);
  const Eigen::Index K = knots.rows();
  for (double fps_out : {30.0, 30000.0 / 1001.0, 24.0, 60.0, 10.0, 15.0}) {
    SplineStream s(3, 15, fps_out);
    std::vector<double> out;
    for (Eigen::Index k = 0; k < K; ++k) {
      // The last knot's plan is resample.h's ghost, 2 y_{K-1} - y_{K-2}.
      const Eigen::VectorXd next = k + 1 < K ? Eigen::VectorXd(knots.row(k + 1).transpose())
                                             : Eigen::VectorXd(2 * knots.row(K - 1).transpose() - knots.row(K - 2).transpose());
      const long before = s.frames_out();
      const long n = s.push(knots.row(k).transpose(), next, out);
      for (long j = before; j < before + n; ++j) {  // frame j leaves with knot ceil(u_j)
        EXPECT_LE(s.position(j), static_cast<double>(k) + 1e-9) << fps_out;
        EXPECT_GT(s.position(j), static_cast<double>(k) - 1 + 1e-9) << fps_out;
      }
    }
    const long frames = s.frames_out();
    ASSERT_EQ(static_cast<std::size_t>(frames * 3), out.size());
    ASSERT_EQ(frames, static_cast<long>(std::floor((K - 1) * fps_out / 15 + 1e-9)) + 1) << fps_out;
    const Eigen::MatrixXd expected = resample_latent(knots, 15, fps_out, frames);
    const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> got(out.data(), frames, 3);
    EXPECT_LE((got - expected).cwiseAbs().maxCoeff(), 1e-12) << fps_out;
  }
}

TEST(SynthSplineStream, AChangedPlanKeepsTheVelocityContinuous) {
  // Every knot's plan is wrong (random): positions still pass through the knots and the one-sided velocities at a
  // knot, sampled finely, agree to O(h); the offline spline through the same knots would not have these tangents.
  const Eigen::MatrixXd knots = random_knots(20, 2, 2), plans = random_knots(20, 2, 3);
  const double fps_in = 15, fps_out = 15 * 1000;  // 1000 output frames per knot
  SplineStream s(2, fps_in, fps_out);
  std::vector<double> out;
  for (Eigen::Index k = 0; k < knots.rows(); ++k) s.push(knots.row(k).transpose(), plans.row(k).transpose(), out);
  const long per = 1000;
  double worst = 0, scale = 0;
  for (long k = 1; k + 1 < knots.rows(); ++k) {
    const long j = k * per;
    for (int d = 0; d < 2; ++d) {
      EXPECT_NEAR(out[static_cast<std::size_t>(j * 2 + d)], knots(k, d), 1e-12);
      const double left = out[static_cast<std::size_t>(j * 2 + d)] - out[static_cast<std::size_t>((j - 1) * 2 + d)];
      const double right = out[static_cast<std::size_t>((j + 1) * 2 + d)] - out[static_cast<std::size_t>(j * 2 + d)];
      worst = std::max(worst, std::abs(left - right) * per);  // velocity jump, knot units per knot interval
      scale = std::max(scale, std::abs(left) * per);
    }
  }
  EXPECT_GT(scale, 0.5);
  EXPECT_LT(worst, 0.05 * scale);
}

TEST(SynthSplineStream, BadArguments) {
  EXPECT_THROW(SplineStream(0, 15, 30), std::invalid_argument);
  EXPECT_THROW(SplineStream(2, 0, 30), std::invalid_argument);
  EXPECT_THROW(SplineStream(2, 15, std::nan("")), std::invalid_argument);
  SplineStream s(2, 15, 30);
  std::vector<double> out;
  EXPECT_THROW(s.push(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(2), out), std::invalid_argument);
}

}  // namespace
}  // namespace coverbal::synth
