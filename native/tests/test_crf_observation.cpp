// SPDX-License-Identifier: GPL-3.0-or-later
// Observation expansion: standardisation, deltas, quantile bins, and the on-the-fly window against an
// explicitly materialised window matrix.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "crf/observation.h"
#include "portable_random.h"

using namespace coverbal::crf;

TEST(CrfObservation, StandardisesAndBinsByTrainingQuantiles) {
  ObservationConfig config;
  config.context = 0;
  config.bins = 4;
  const Eigen::MatrixXd x = Eigen::VectorXd::LinSpaced(8, 1, 8);  // 1, 2, ..., 8
  const ObservationMap map = ObservationMap::fit(config, {x});
  EXPECT_NEAR(map.mean()[0], 4.5, 1e-12);
  EXPECT_NEAR(map.scale()[0], std::sqrt(5.25), 1e-12);
  EXPECT_NEAR(map.delta_mean()[0], 1.0, 1e-12);
  ASSERT_EQ(map.base_dimension(), 1 + 1 + 4);
  // quantile edges: order statistics 2, 4, 6 (0-based) -> values 3, 5, 7: two training frames per bin
  ASSERT_EQ(map.bin_edges().cols(), 3);
  EXPECT_EQ(map.bin_edges()(0, 0), 3);
  EXPECT_EQ(map.bin_edges()(0, 1), 5);
  EXPECT_EQ(map.bin_edges()(0, 2), 7);
  const Eigen::MatrixXd base = map.expand(x);
  for (int t = 0; t < 8; ++t) {
    EXPECT_NEAR(base(t, 0), (x(t, 0) - 4.5) / std::sqrt(5.25), 1e-12);
    EXPECT_NEAR(base(t, 1), t == 0 ? 0.0 : 0.0, 1e-12);  // constant delta 1 - mean 1 = 0 (scale left at 1)
    EXPECT_EQ(base.row(t).tail(4).sum(), 1.0);
    EXPECT_EQ(base(t, 2 + t / 2), 1.0) << "frame " << t;
  }
  // values beyond the training range fall into the outer bins
  Eigen::MatrixXd outside(2, 1);
  outside << -100, 100;
  const Eigen::MatrixXd b2 = map.expand(outside);
  EXPECT_EQ(b2(0, 2), 1.0);
  EXPECT_EQ(b2(1, 5), 1.0);
}

// T frames of 2 standard-normal features.
static Eigen::MatrixXd random_features(int T, std::mt19937& rng) {
  coverbal::testing::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd x(T, 2);
  for (int t = 0; t < T; ++t) x.row(t) << n(rng), n(rng);
  return x;
}

// A map (context 2, the given lag, 3 bins) fitted to T random frames.
static ObservationMap random_map(int lag, int T, std::mt19937& rng) {
  ObservationConfig config;
  config.context = 2;
  config.lag = lag;
  config.bins = 3;
  return ObservationMap::fit(config, {random_features(T, rng)});
}

TEST(CrfObservation, WindowScoresMatchMaterialisedWindow) {
  std::mt19937 rng(5);
  coverbal::testing::normal_distribution<double> n(0.0, 1.0);
  for (int lag : {-3, 0, 2, 9}) {
    for (int T : {1, 2, 6, 40}) {
      const ObservationMap map = random_map(lag, T, rng);
      const ObservationConfig& config = map.config();
      const Eigen::MatrixXd base = map.expand(random_features(T, rng));
      const Eigen::Index B = map.base_dimension(), F = map.state_feature_count(), K = 3;
      // materialised window: row t = [1, base[clamp(t - lag - w)], ..., base[clamp(t - lag + w)]]
      Eigen::MatrixXd window(T, F);
      for (int t = 0; t < T; ++t) {
        window(t, 0) = 1;
        for (int i = 0; i < 2 * config.context + 1; ++i) {
          const int src = std::clamp(t - lag - config.context + i, 0, T - 1);
          window.block(t, 1 + i * B, 1, B) = base.row(src);
        }
      }
      Eigen::MatrixXd w(F, K);
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = n(rng);
      FrameMatrix unary;
      map.unary_scores(base, w, unary);
      const Eigen::MatrixXd expected = window * w;
      EXPECT_LT((unary - expected).cwiseAbs().maxCoeff(), 1e-12) << "lag " << lag << " T " << T;
      FrameMatrix d_unary(T, K);
      for (Eigen::Index i = 0; i < d_unary.size(); ++i) d_unary.data()[i] = n(rng);
      Eigen::MatrixXd grad = Eigen::MatrixXd::Zero(F, K);
      map.accumulate_weight_gradient(base, d_unary, grad);
      const Eigen::MatrixXd expected_grad = window.transpose() * d_unary;
      EXPECT_LT((grad - expected_grad).cwiseAbs().maxCoeff(), 1e-11) << "lag " << lag << " T " << T;
    }
  }
}

// Largest |a_k - b_k| (a loop: GCC 12 warns, wrongly, about Eigen's vectorised reduction over 3 doubles).
static double max_difference(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b) {
  double worst = 0;
  for (Eigen::Index k = 0; k < a.size(); ++k) worst = std::max(worst, std::abs(a(k) - b(k)));
  return worst;
}

TEST(CrfObservation, UnaryAtIsTheMaterialisedWindowOfTheFramesThatArrived) {
  // unary_at(t, newest): the window of frame t with every frame past `newest` taken as frame `newest` (brute force:
  // the materialised window of the sequence cut after `newest`), and row t of unary_scores when newest = T - 1.
  std::mt19937 rng(8);
  coverbal::testing::normal_distribution<double> n(0.0, 1.0);
  for (int lag : {-2, 0, 3}) {
    const int T = 12;
    const ObservationMap map = random_map(lag, T, rng);
    const ObservationConfig& config = map.config();
    const Eigen::MatrixXd base = map.expand(random_features(T, rng));
    const Eigen::Index B = map.base_dimension(), F = map.state_feature_count(), K = 3;
    Eigen::MatrixXd w(F, K);
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = n(rng);
    FrameMatrix whole;
    map.unary_scores(base, w, whole);
    Eigen::RowVectorXd got(K);
    for (int t = 0; t < T; ++t) {
      for (int newest = t; newest < T; ++newest) {
        Eigen::RowVectorXd window(F);
        window(0) = 1;
        for (int i = 0; i < 2 * config.context + 1; ++i)
          window.segment(1 + i * B, B) = base.row(std::clamp(t - lag - config.context + i, 0, newest));
        map.unary_at(base, w, t, newest, got.data());
        const Eigen::RowVectorXd expected = window * w;
        ASSERT_LT(max_difference(got, expected), 1e-12) << "lag " << lag << " t " << t << " newest " << newest;
      }
      map.unary_at(base, w, t, T - 1, got.data());
      EXPECT_LT(max_difference(got, whole.row(t)), 1e-12);
    }
    EXPECT_THROW(map.unary_at(base, w, 5, 4, got.data()), std::invalid_argument);
    EXPECT_THROW(map.unary_at(base, w, 0, T, got.data()), std::invalid_argument);
  }
}

TEST(CrfObservation, RejectsBadInput) {
  ObservationConfig config;
  config.bins = 1;
  EXPECT_THROW(config.check(), std::invalid_argument);
  config = ObservationConfig();
  config.values = config.deltas = false;
  config.bins = 0;
  EXPECT_THROW(config.check(), std::invalid_argument);
  config = ObservationConfig();
  Eigen::MatrixXd x = Eigen::MatrixXd::Ones(4, 2);
  const ObservationMap map = ObservationMap::fit(config, {x});
  EXPECT_THROW(map.expand(Eigen::MatrixXd::Ones(4, 3)), std::invalid_argument);
  x(2, 1) = std::nan("");
  EXPECT_THROW(map.expand(x), std::invalid_argument);
  EXPECT_THROW(ObservationMap::fit(config, {x}), std::invalid_argument);
  EXPECT_THROW(ObservationMap::fit(config, {}), std::invalid_argument);
}
