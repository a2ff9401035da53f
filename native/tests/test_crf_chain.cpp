// SPDX-License-Identifier: GPL-3.0-or-later
// Chain inference against brute-force enumeration of all K^T label paths (the CRFsuite debug check), plus
// stability on a 100k-frame chain.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "crf/chain.h"
#include "crf_chains.h"

using coverbal::crf::ChainInference;
using coverbal::crf::ChainWeights;
using coverbal::crf::FrameMatrix;
using coverbal::crf::path_score;

namespace {

using Problem = coverbal::testing::ChainProblem;
using coverbal::testing::random_chain_problem;

// Everything by enumeration: log Z, marginals [T][K], pairwise [K][K], best path.
struct BruteForce {
  double log_z;
  FrameMatrix marginals;
  Eigen::MatrixXd pairs;
  std::vector<int> best;
  double best_score;
};

BruteForce enumerate(const Problem& p) {
  const int T = static_cast<int>(p.unary.rows()), K = static_cast<int>(p.unary.cols());
  long paths = 1;
  for (int t = 0; t < T; ++t) paths *= K;
  std::vector<double> scores(static_cast<size_t>(paths));
  std::vector<int> y(static_cast<size_t>(T));
  BruteForce b;
  b.best_score = -INFINITY;
  double max_score = -INFINITY;
  for (long code = 0; code < paths; ++code) {
    long c = code;
    for (int t = 0; t < T; ++t, c /= K) y[static_cast<size_t>(t)] = static_cast<int>(c % K);
    scores[static_cast<size_t>(code)] = path_score(p.unary, p.chain, y);
    max_score = std::max(max_score, scores[static_cast<size_t>(code)]);
    if (scores[static_cast<size_t>(code)] > b.best_score) {
      b.best_score = scores[static_cast<size_t>(code)];
      b.best = y;
    }
  }
  double z = 0;
  for (double s : scores) z += std::exp(s - max_score);
  b.log_z = max_score + std::log(z);
  b.marginals = FrameMatrix::Zero(T, K);
  b.pairs = Eigen::MatrixXd::Zero(K, K);
  for (long code = 0; code < paths; ++code) {
    long c = code;
    for (int t = 0; t < T; ++t, c /= K) y[static_cast<size_t>(t)] = static_cast<int>(c % K);
    const double prob = std::exp(scores[static_cast<size_t>(code)] - b.log_z);
    for (int t = 0; t < T; ++t) {
      b.marginals(t, y[static_cast<size_t>(t)]) += prob;
      if (t > 0) b.pairs(y[static_cast<size_t>(t - 1)], y[static_cast<size_t>(t)]) += prob;
    }
  }
  return b;
}

}  // namespace

TEST(CrfChain, MatchesBruteForceOnTinyChains) {
  std::mt19937 rng(1234);
  ChainInference inference;  // reused across sizes: exercises buffer growth and reuse
  int checked = 0;
  for (int K : {1, 2, 3, 4}) {
    for (int T : {1, 2, 3, 5, 7}) {
      if (std::pow(K, T) > 20000) continue;
      for (int trial = 0; trial < 5; ++trial) {
        const Problem p = random_chain_problem(T, K, rng);
        const BruteForce b = enumerate(p);
        const double log_z = inference.forward_backward(p.unary, p.chain);
        EXPECT_NEAR(log_z, b.log_z, 1e-10) << "K=" << K << " T=" << T;
        FrameMatrix m;
        inference.marginals(m);
        EXPECT_LT((m - b.marginals).cwiseAbs().maxCoeff(), 1e-10) << "K=" << K << " T=" << T;
        Eigen::MatrixXd pairs;
        inference.expected_transitions(p.unary, p.chain, pairs);
        EXPECT_LT((pairs - b.pairs).cwiseAbs().maxCoeff(), 1e-10) << "K=" << K << " T=" << T;
        std::vector<int> path;
        const double best = inference.viterbi(p.unary, p.chain, path);
        EXPECT_NEAR(best, b.best_score, 1e-10) << "K=" << K << " T=" << T;
        EXPECT_NEAR(path_score(p.unary, p.chain, path), b.best_score, 1e-10);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 60);
}

namespace {
// Reference forward-backward in long double without renormalisation (the textbook recursion), for the long
// chain: 11 more bits of mantissa make its rounding ~2000x smaller than double's. Returns log Z, fills
// marginals [T][K].
long double reference_marginals(const Problem& p, FrameMatrix& marginals) {
  const Eigen::Index T = p.unary.rows();
  const int K = static_cast<int>(p.unary.cols());
  using Row = std::vector<long double>;
  std::vector<Row> alpha(static_cast<size_t>(T), Row(static_cast<size_t>(K)));
  std::vector<Row> beta(static_cast<size_t>(T), Row(static_cast<size_t>(K)));
  auto lse = [](const Row& v) {
    long double m = v[0];
    for (long double x : v) m = std::max(m, x);
    long double s = 0;
    for (long double x : v) s += std::exp(x - m);
    return m + std::log(s);
  };
  Row tmp(static_cast<size_t>(K));
  for (int k = 0; k < K; ++k) alpha[0][static_cast<size_t>(k)] = (long double)p.chain.start[k] + p.unary(0, k);
  for (Eigen::Index t = 1; t < T; ++t)
    for (int k = 0; k < K; ++k) {
      for (int j = 0; j < K; ++j)
        tmp[static_cast<size_t>(j)] = alpha[static_cast<size_t>(t - 1)][static_cast<size_t>(j)] + p.chain.transition(j, k);
      alpha[static_cast<size_t>(t)][static_cast<size_t>(k)] = (long double)p.unary(t, k) + lse(tmp);
    }
  for (int k = 0; k < K; ++k) beta[static_cast<size_t>(T - 1)][static_cast<size_t>(k)] = p.chain.end[k];
  for (Eigen::Index t = T - 2; t >= 0; --t)
    for (int j = 0; j < K; ++j) {
      for (int k = 0; k < K; ++k)
        tmp[static_cast<size_t>(k)] = (long double)p.chain.transition(j, k) + p.unary(t + 1, k) +
                                      beta[static_cast<size_t>(t + 1)][static_cast<size_t>(k)];
      beta[static_cast<size_t>(t)][static_cast<size_t>(j)] = lse(tmp);
    }
  for (int k = 0; k < K; ++k)
    tmp[static_cast<size_t>(k)] = alpha[static_cast<size_t>(T - 1)][static_cast<size_t>(k)] + p.chain.end[k];
  const long double log_z = lse(tmp);
  marginals.resize(T, K);
  for (Eigen::Index t = 0; t < T; ++t)
    for (int k = 0; k < K; ++k)
      marginals(t, k) = static_cast<double>(
          std::exp(alpha[static_cast<size_t>(t)][static_cast<size_t>(k)] + beta[static_cast<size_t>(t)][static_cast<size_t>(k)] - log_z));
  return log_z;
}
}  // namespace

TEST(CrfChain, LongChainMatchesExtendedPrecisionReference) {
  // 100k frames with large scores: log Z ~ 3e6. A plain double recursion loses ~1e-6 in the marginals here
  // (rounding of messages of that size accumulates); exact probabilities plain exp() would overflow at once.
  std::mt19937 rng(99);
  const int T = 100000, K = 3;
  const Problem p = random_chain_problem(T, K, rng, 20.0);
  ChainInference inference;
  const double log_z = inference.forward_backward(p.unary, p.chain);
  ASSERT_TRUE(std::isfinite(log_z));
  FrameMatrix m, reference;
  inference.marginals(m);
  const long double reference_log_z = reference_marginals(p, reference);
  EXPECT_NEAR(log_z, static_cast<double>(reference_log_z), 1e-12 * std::abs(log_z));
  EXPECT_LT((m - reference).cwiseAbs().maxCoeff(), 1e-9);
  Eigen::MatrixXd pairs;
  inference.expected_transitions(p.unary, p.chain, pairs);
  EXPECT_NEAR(pairs.sum(), T - 1, 1e-6);
  // pairwise marginals are consistent with the unary ones: sum_j pairs[j][k] = sum_{t>=1} p(y_t = k)
  const Eigen::RowVectorXd later = m.bottomRows(T - 1).colwise().sum();
  EXPECT_LT((pairs.colwise().sum() - later).cwiseAbs().maxCoeff(), 1e-6);

  std::vector<int> path;
  const double best = inference.viterbi(p.unary, p.chain, path);
  ASSERT_EQ(path.size(), static_cast<size_t>(T));
  EXPECT_NEAR(path_score(p.unary, p.chain, path), best, 1e-9 * std::abs(best));
  EXPECT_LE(best, log_z);  // max <= logsumexp
}

TEST(CrfChain, RejectsMisuse) {
  ChainInference inference;
  ChainWeights chain = ChainWeights::zeros(2);
  FrameMatrix wrong(4, 3);
  wrong.setZero();
  EXPECT_THROW(inference.forward_backward(wrong, chain), std::invalid_argument);
  FrameMatrix empty(0, 2);
  EXPECT_THROW(inference.forward_backward(empty, chain), std::invalid_argument);
  FrameMatrix m;
  EXPECT_THROW(inference.marginals(m), std::invalid_argument);
  FrameMatrix ok = FrameMatrix::Zero(3, 2);
  EXPECT_THROW(path_score(ok, chain, {0, 2, 1}), std::invalid_argument);
  EXPECT_THROW(path_score(ok, chain, {0, 1}), std::invalid_argument);
}
