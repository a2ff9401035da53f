// SPDX-License-Identifier: GPL-3.0-or-later
// Training end to end: a synthetic sequence task whose label depends on past context that a per-frame
// classifier cannot see (the CRF must clearly win), early stopping, cancellation, logging.
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "crf/train.h"
#include "portable_random.h"

using namespace coverbal::crf;

namespace {

// A latch over K labels: the label changes only at segment starts, and only there does channel k of the
// D = K observation channels carry a pulse saying "now label k". Between pulses every channel is pure noise,
// so a per-frame classifier (even with a +-1 frame window) only sees the label near a segment start.
struct LatchData {
  std::vector<Eigen::MatrixXd> x;
  std::vector<std::vector<int>> y;
};

LatchData make_latch(int sequences, int length, int K, std::mt19937& rng) {
  coverbal::testing::normal_distribution<double> noise(0.0, 0.15);
  coverbal::testing::uniform_int_distribution<int> segment(8, 40), other(1, K - 1);
  LatchData d;
  for (int n = 0; n < sequences; ++n) {
    Eigen::MatrixXd x(length, K);
    std::vector<int> y(static_cast<size_t>(length));
    int label = 0, left = segment(rng);
    for (int t = 0; t < length; ++t) {
      for (int k = 0; k < K; ++k) x(t, k) = noise(rng);
      if (--left == 0 || t == 0) {
        if (t > 0) label = (label + other(rng)) % K;
        left = segment(rng);
        x(t, label) += 2.0;
      }
      y[static_cast<size_t>(t)] = label;
    }
    d.x.push_back(x);
    d.y.push_back(y);
  }
  return d;
}

struct Scores {
  double accuracy, balanced_accuracy;
};

Scores evaluate(const CrfModel& model, const LatchData& test) {
  const int K = model.num_labels();
  std::vector<double> correct(static_cast<size_t>(K)), total(static_cast<size_t>(K));
  double hits = 0, frames = 0;
  ChainInference workspace;
  for (size_t n = 0; n < test.x.size(); ++n) {
    const Prediction p = model.predict(test.x[n], &workspace);
    for (size_t t = 0; t < p.labels.size(); ++t) {
      const int truth = test.y[n][t];
      total[static_cast<size_t>(truth)] += 1;
      if (p.labels[t] == truth) {
        correct[static_cast<size_t>(truth)] += 1;
        hits += 1;
      }
      frames += 1;
    }
  }
  double balanced = 0;
  for (int k = 0; k < K; ++k) balanced += correct[static_cast<size_t>(k)] / total[static_cast<size_t>(k)] / K;
  return {hits / frames, balanced};
}

}  // namespace

TEST(CrfTrain, ChainBeatsPerFrameClassifierOnLatchTask) {
  std::mt19937 rng(2024);
  const int K = 3;
  const LatchData train = make_latch(16, 300, K, rng), test = make_latch(8, 300, K, rng);
  TrainConfig config;
  config.observation.context = 1;
  config.observation.bins = 0;
  config.l2 = 1e-3;

  const TrainResult crf = train_crf(train.x, train.y, {"a", "b", "c"}, config);
  config.transitions = false;
  const TrainResult per_frame = train_crf(train.x, train.y, {"a", "b", "c"}, config);

  const Scores s_crf = evaluate(crf.model, test), s_frame = evaluate(per_frame.model, test);
  RecordProperty("crf_balanced_accuracy", std::to_string(s_crf.balanced_accuracy));
  RecordProperty("per_frame_balanced_accuracy", std::to_string(s_frame.balanced_accuracy));
  EXPECT_GT(s_crf.accuracy, 0.95) << crf.stop_reason;
  EXPECT_GT(s_crf.balanced_accuracy, 0.95);
  EXPECT_LT(s_frame.balanced_accuracy, 0.6);  // chance is 1/3; the pulses cover only a few frames
  EXPECT_GT(s_crf.balanced_accuracy - s_frame.balanced_accuracy, 0.3);
  ASSERT_FALSE(crf.log.empty());
  EXPECT_LT(crf.log.back().loss, crf.log.front().loss);
  // the learned chain prefers staying: every diagonal transition beats every off-diagonal one
  const Eigen::MatrixXd& A = crf.model.chain.transition;
  EXPECT_GT(A.diagonal().minCoeff(), (A - 1e9 * Eigen::MatrixXd::Identity(K, K)).maxCoeff());
}

TEST(CrfTrain, EarlyStoppingKeepsBestHeldOutWeights) {
  std::mt19937 rng(8);
  const LatchData train = make_latch(6, 200, 2, rng);
  TrainConfig config;
  config.observation.context = 4;
  config.observation.bins = 6;  // many features for little data: the held-out loss turns up
  config.l2 = 0;
  config.holdout_fraction = 0.3;
  config.stopping.patience = 3;
  const TrainResult r = train_crf(train.x, train.y, {"off", "on"}, config);
  ASSERT_FALSE(r.log.empty());
  EXPECT_GT(r.heldout_frames, 0);
  EXPECT_EQ(r.training_frames + r.heldout_frames, 6 * 200);
  double best = 1e300;
  int best_iteration = 0;
  for (const auto& e : r.log) {
    ASSERT_TRUE(std::isfinite(e.heldout_loss));
    if (e.heldout_loss < best) {
      best = e.heldout_loss;
      best_iteration = e.iteration;
    }
  }
  EXPECT_EQ(r.best_iteration, best_iteration);
  // with this many features and no L2 the held-out loss turns up long before convergence
  ASSERT_EQ(r.stop_reason.rfind("early stopping", 0), 0u) << r.stop_reason;
  EXPECT_EQ(static_cast<int>(r.log.size()), best_iteration + config.stopping.patience);
  EXPECT_LT(r.log.back().loss, r.log[static_cast<size_t>(best_iteration - 1)].loss);  // training loss still falling
}

TEST(CrfTrain, CancelReturnsBestSoFar) {
  std::mt19937 rng(9);
  const LatchData train = make_latch(4, 200, 2, rng);
  TrainConfig config;
  int calls = 0;
  coverbal::Progress progress([&](double, const std::string&) { return ++calls < 5; });
  const TrainResult r = train_crf(train.x, train.y, {"off", "on"}, config, {}, progress);
  EXPECT_TRUE(r.cancelled);
  EXPECT_NO_THROW(r.model.check());
  EXPECT_LE(r.log.size(), 5u);
}

TEST(CrfTrain, RejectsBadInput) {
  std::mt19937 rng(10);
  LatchData d = make_latch(2, 20, 2, rng);
  TrainConfig config;
  EXPECT_THROW(train_crf(d.x, d.y, {"only"}, config), std::invalid_argument);  // labels 1 out of range
  d.y[1].pop_back();
  EXPECT_THROW(train_crf(d.x, d.y, {"off", "on"}, config), std::invalid_argument);
  config.holdout_fraction = 1.0;
  EXPECT_THROW(config.check(), std::invalid_argument);
}
