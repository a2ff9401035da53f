// SPDX-License-Identifier: GPL-3.0-or-later
// Gesture Amount (crf/model.h): the shifted decision against brute-force enumeration of every label path of the
// shifted scores, monotone in the amount, 0 identical to the model's own decision, the range refused outside.
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "crf/train.h"
#include "portable_random.h"

using namespace coverbal::crf;

namespace {

// Sequences of D = 2 noisy channels whose mean says the label (two labels, or K levels) at some frames only.
struct Data {
  std::vector<Eigen::MatrixXd> x;
  std::vector<std::vector<int>> y;
};

Data make_data(int sequences, int length, int K, std::mt19937& rng) {
  coverbal::testing::normal_distribution<double> noise(0.0, 0.8);
  coverbal::testing::uniform_int_distribution<int> run(5, 30), level(0, K - 1);
  Data d;
  for (int n = 0; n < sequences; ++n) {
    Eigen::MatrixXd x(length, 2);
    std::vector<int> y(static_cast<size_t>(length));
    int label = level(rng), left = run(rng);
    for (int t = 0; t < length; ++t) {
      if (--left == 0) {
        label = level(rng);
        left = run(rng);
      }
      x(t, 0) = label + noise(rng);
      x(t, 1) = noise(rng);
      y[static_cast<size_t>(t)] = label;
    }
    d.x.push_back(x);
    d.y.push_back(y);
  }
  return d;
}

CrfModel trained(int K, std::mt19937& rng) {
  const Data train = make_data(12, 200, K, rng);
  TrainConfig config;
  config.observation.context = 1;
  config.observation.bins = 0;
  config.l2 = 1e-2;
  std::vector<std::string> names;
  for (int k = 0; k < K; ++k) names.push_back("level" + std::to_string(k));
  return train_crf(train.x, train.y, names, config).model;
}

long level_sum(const std::vector<int>& labels) {
  long s = 0;
  for (int v : labels) s += v;
  return s;
}

}  // namespace

TEST(GestureAmount, LevelsAreOrderedFromRestUp) {
  EXPECT_EQ(gesture_levels(2), Eigen::RowVector2d(0, 1));
  EXPECT_EQ(gesture_levels(3), Eigen::RowVector3d(0, 0.5, 1));
  EXPECT_EQ(gesture_levels(1), Eigen::RowVectorXd::Zero(1));
}

TEST(GestureAmount, OutOfRangeOrNonFiniteIsRefusedNamingTheRange) {
  for (double bad : {-1.01, 1.5, double(NAN), double(INFINITY), -double(INFINITY)}) {
    try {
      check_gesture_amount(bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("from -1 to 1"), std::string::npos) << e.what();
    }
  }
  for (double good : {-1.0, -0.3, 0.0, 0.7, 1.0}) EXPECT_NO_THROW(check_gesture_amount(good));
}

TEST(GestureAmount, ShiftedDecisionMatchesBruteForceOnShortChains) {
  std::mt19937 rng(11);
  for (int K : {2, 3}) {
    const CrfModel model = trained(K, rng);
    const Data test = make_data(6, 7, K, rng);  // K^7 paths each
    for (const Eigen::MatrixXd& x : test.x) {
      for (double amount : {-1.0, -0.4, 0.0, 0.3, 0.8, 1.0}) {
        const Prediction p = model.predict(x, amount);
        FrameMatrix unary = model.unary_scores(x);
        unary.rowwise() += p.gesture_bias * gesture_levels(K);
        if (amount == 0) { EXPECT_EQ(p.gesture_bias, 0); }
        if (amount > 0) { EXPECT_GT(p.gesture_bias, 0); }
        if (amount < 0) { EXPECT_LT(p.gesture_bias, 0); }
        const int T = static_cast<int>(x.rows());
        long paths = 1;
        for (int t = 0; t < T; ++t) paths *= K;
        std::vector<int> y(static_cast<size_t>(T)), best;
        double best_score = -INFINITY, max_score = -INFINITY;
        std::vector<double> scores(static_cast<size_t>(paths));
        for (long code = 0; code < paths; ++code) {
          long c = code;
          for (int t = 0; t < T; ++t, c /= K) y[static_cast<size_t>(t)] = static_cast<int>(c % K);
          const double s = path_score(unary, model.chain, y);
          scores[static_cast<size_t>(code)] = s;
          max_score = std::max(max_score, s);
          if (s > best_score) {
            best_score = s;
            best = y;
          }
        }
        double z = 0;
        for (double s : scores) z += std::exp(s - max_score);
        const double log_z = max_score + std::log(z);
        EXPECT_EQ(p.labels, best) << "K " << K << " amount " << amount;
        EXPECT_NEAR(p.log_partition, log_z, 1e-9);
        // the bias hits the documented expected share (by enumeration), unless it sits at an end of the bracket
        const Eigen::RowVectorXd g = gesture_levels(K);
        double e = 0, e0 = 0;
        {
          FrameMatrix own = model.unary_scores(x);
          double m0 = -INFINITY;
          std::vector<double> s0(static_cast<size_t>(paths));
          for (long code = 0; code < paths; ++code) {
            long c = code;
            for (int t = 0; t < T; ++t, c /= K) y[static_cast<size_t>(t)] = static_cast<int>(c % K);
            s0[static_cast<size_t>(code)] = path_score(own, model.chain, y);
            m0 = std::max(m0, s0[static_cast<size_t>(code)]);
          }
          double z0 = 0;
          for (double v : s0) z0 += std::exp(v - m0);
          for (long code = 0; code < paths; ++code) {
            long c = code;
            double level = 0;
            for (int t = 0; t < T; ++t, c /= K) level += g(static_cast<int>(c % K));
            e0 += std::exp(s0[static_cast<size_t>(code)] - m0 - std::log(z0)) * level / T;
            e += std::exp(scores[static_cast<size_t>(code)] - log_z) * level / T;
          }
        }
        const double target = amount > 0 ? e0 + amount * (1 - e0) : e0 * (1 + amount);
        if (std::abs(p.gesture_bias) < kGestureAmountMaxBias - 1e-6) {
          EXPECT_NEAR(e, target, 1e-6) << amount;
        }
        // marginals of the shifted model: p(y_0 = k)
        for (int k = 0; k < K; ++k) {
          double m = 0;
          for (long code = 0; code < paths; ++code)
            if (code % K == k) m += std::exp(scores[static_cast<size_t>(code)] - log_z);
          EXPECT_NEAR(p.marginals(0, k), m, 1e-9);
        }
      }
    }
  }
}

TEST(GestureAmount, ZeroIsTheModelsOwnDecisionAndMoreNeverMeansLess) {
  std::mt19937 rng(5);
  for (int K : {2, 4}) {
    const CrfModel model = trained(K, rng);
    const Data test = make_data(10, 300, K, rng);
    long below = 0, own = 0, above = 0;
    for (const Eigen::MatrixXd& x : test.x) {
      const Prediction base = model.predict(x);
      const Prediction zero = model.predict(x, 0.0);
      EXPECT_EQ(zero.labels, base.labels);
      EXPECT_EQ(zero.marginals, base.marginals);
      long previous = -1;
      for (int i = -10; i <= 10; ++i) {
        const long s = level_sum(model.predict(x, i / 10.0).labels);
        EXPECT_GE(s, previous) << "K " << K << " amount " << i / 10.0;  // the documented monotonicity
        previous = s;
      }
      below += level_sum(model.predict(x, -1.0).labels);
      own += level_sum(base.labels);
      above += level_sum(model.predict(x, 1.0).labels);
    }
    // and the control does something on data where the model is unsure
    EXPECT_LT(below, own) << "K " << K;
    EXPECT_GT(above, own) << "K " << K;
  }
}
