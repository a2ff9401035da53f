// SPDX-License-Identifier: GPL-3.0-or-later
// Fixed-lag Viterbi (crf/fixed_lag.h) against the offline decoder and brute force: the same path when the lag
// covers the chain, the offline path's prefix rule for every lag, the lag-0 rule, labels in order, and reuse.
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "crf/chain.h"
#include "crf/fixed_lag.h"
#include "crf_chains.h"

using coverbal::crf::ChainInference;
using coverbal::crf::ChainWeights;
using coverbal::crf::FixedLagViterbi;
using coverbal::crf::FrameMatrix;
using coverbal::crf::path_score;

namespace {

using Problem = coverbal::testing::ChainProblem;
using coverbal::testing::random_chain_problem;

// Every label the decoder gives for the chain, in frame order: pushed one frame at a time, then finished.
std::vector<int> decode(FixedLagViterbi& d, const FrameMatrix& unary) {
  std::vector<int> out;
  for (Eigen::Index t = 0; t < unary.rows(); ++t) {
    int label = -1;
    const long long before = d.frames_decided();
    if (d.push(unary.row(t).data(), &label)) {
      EXPECT_EQ(d.frames_decided(), before + 1);
      EXPECT_EQ(d.frames_decided(), t + 1 - d.lag());  // one per push once `lag` frames follow
      out.push_back(label);
    } else {
      EXPECT_LT(t, d.lag());
    }
  }
  d.finish(out);
  EXPECT_EQ(d.frames_pushed(), 0);  // finish resets for the next chain
  return out;
}

// The best path over all K^T by enumeration (the score of crf/chain.h).
std::vector<int> brute_force_best(const Problem& p) {
  const int T = static_cast<int>(p.unary.rows()), K = static_cast<int>(p.unary.cols());
  std::vector<int> y(static_cast<size_t>(T), 0), best;
  double best_score = -INFINITY;
  while (true) {
    const double s = path_score(p.unary, p.chain, y);
    if (s > best_score) {
      best_score = s;
      best = y;
    }
    int t = 0;
    while (t < T && ++y[static_cast<size_t>(t)] == K) y[static_cast<size_t>(t++)] = 0;
    if (t == T) break;
  }
  return best;
}

}  // namespace

TEST(CrfFixedLag, ALagCoveringTheChainGivesTheOfflinePathBitForBit) {
  // lag >= T: every frame is decided by finish(), with the end weights, as offline.
  std::mt19937 rng(11);
  ChainInference offline;
  for (int K : {1, 2, 3, 5}) {
    for (int T : {1, 2, 3, 7, 40}) {
      const Problem p = random_chain_problem(T, K, rng);
      std::vector<int> expected;
      offline.viterbi(p.unary, p.chain, expected);
      for (int lag : {T, T + 5}) {
        FixedLagViterbi d(p.chain, lag);
        EXPECT_EQ(decode(d, p.unary), expected) << "K=" << K << " T=" << T << " lag=" << lag;
      }
      if (T <= 7 && K <= 3) {
        FixedLagViterbi d(p.chain, T);
        EXPECT_EQ(decode(d, p.unary), brute_force_best(p)) << "K=" << K << " T=" << T;
      }
    }
  }
}

TEST(CrfFixedLag, EachLabelIsTheOfflinePathOfTheFramesSeenSoFarWithoutEndWeights) {
  // The definition, checked from the outside: frame t's label is frame t of the offline best path of frames
  // 0..t+lag with the end weights set to zero (the chain may go on); the last `lag` are the whole chain's path.
  std::mt19937 rng(12);
  ChainInference offline;
  for (int K : {2, 3}) {
    const Problem p = random_chain_problem(60, K, rng);
    std::vector<int> whole;
    offline.viterbi(p.unary, p.chain, whole);
    ChainWeights open = p.chain;
    open.end.setZero();
    for (int lag : {0, 1, 2, 5, 13}) {
      FixedLagViterbi d(p.chain, lag);
      const std::vector<int> got = decode(d, p.unary);
      ASSERT_EQ(got.size(), whole.size());
      for (int t = 0; t + lag < 60; ++t) {
        std::vector<int> prefix_path;
        offline.viterbi(p.unary.topRows(t + lag + 1), open, prefix_path);
        EXPECT_EQ(got[static_cast<size_t>(t)], prefix_path[static_cast<size_t>(t)]) << "lag " << lag << " t " << t;
      }
      for (int t = std::max(0, 60 - lag); t < 60; ++t)
        EXPECT_EQ(got[static_cast<size_t>(t)], whole[static_cast<size_t>(t)]) << "lag " << lag << " t " << t;
    }
  }
}

TEST(CrfFixedLag, AgreementWithOfflineGrowsWithTheLag) {
  // Weakly coupled chains (unary dominates): a short lag already agrees almost everywhere; a longer lag never
  // agrees less on average over many chains.
  std::mt19937 rng(13);
  ChainInference offline;
  std::vector<double> agreement;
  for (int lag : {0, 1, 2, 4, 8, 16}) {
    long same = 0, total = 0;
    std::mt19937 chains(99);
    for (int c = 0; c < 40; ++c) {
      Problem p = random_chain_problem(200, 2, chains);
      p.chain.transition *= 0.5;
      std::vector<int> whole;
      offline.viterbi(p.unary, p.chain, whole);
      FixedLagViterbi d(p.chain, lag);
      const std::vector<int> got = decode(d, p.unary);
      for (size_t t = 0; t < got.size(); ++t) same += got[t] == whole[t];
      total += static_cast<long>(got.size());
    }
    agreement.push_back(static_cast<double>(same) / static_cast<double>(total));
  }
  for (size_t i = 1; i < agreement.size(); ++i) EXPECT_GE(agreement[i], agreement[i - 1] - 1e-3) << i;
  // Measured 0.868, 0.971, 0.993, 0.999, 1, 1 for lags 0, 1, 2, 4, 8, 16.
  EXPECT_GT(agreement[2], 0.98);   // lag 2
  EXPECT_GT(agreement.back(), 0.9999);
  EXPECT_LT(agreement[0], 0.95);   // lag 0 does differ: the test can see a lag that is too short
}

TEST(CrfFixedLag, ReusedAfterFinishAndResetAndRefusesBadArguments) {
  std::mt19937 rng(14);
  const Problem a = random_chain_problem(30, 3, rng), b = random_chain_problem(17, 3, rng);
  FixedLagViterbi d(a.chain, 4);
  const std::vector<int> first = decode(d, a.unary);
  int label = 0;
  for (int t = 0; t < 9; ++t) d.push(b.unary.row(t).data(), &label);  // a chain abandoned half way
  d.reset();
  EXPECT_EQ(decode(d, a.unary), first);
  std::vector<int> none;
  d.finish(none);
  EXPECT_TRUE(none.empty());  // nothing pushed, nothing decided
  EXPECT_THROW(FixedLagViterbi(a.chain, -1), std::invalid_argument);
  ChainWeights bad = a.chain;
  bad.end.resize(2);
  EXPECT_THROW(FixedLagViterbi(bad, 2), std::invalid_argument);
}

TEST(CrfFixedLag, LongChainsStayExact) {
  // 100k frames: delta is re-centred every frame as offline, so with a lag covering the chain the two agree on
  // every frame; with a 64-frame ring reused 100k times, almost every frame.
  std::mt19937 rng(15);
  Problem p = random_chain_problem(100000, 2, rng, 1.0);
  p.chain.transition *= 0.5;
  ChainInference offline;
  std::vector<int> whole;
  offline.viterbi(p.unary, p.chain, whole);
  FixedLagViterbi covering(p.chain, 100000);
  EXPECT_EQ(decode(covering, p.unary), whole);
  FixedLagViterbi d(p.chain, 64);
  const std::vector<int> got = decode(d, p.unary);
  long same = 0;
  for (size_t t = 0; t < got.size(); ++t) same += got[t] == whole[t];
  EXPECT_GT(static_cast<double>(same) / static_cast<double>(whole.size()), 0.9999);
}
