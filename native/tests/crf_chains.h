// SPDX-License-Identifier: GPL-3.0-or-later
// Random chain problems for the chain-inference tests (test_crf_chain, test_crf_fixed_lag): unary [T][K] and
// start / end / transition weights, every entry N(0, scale^2) from a portable generator (same draws everywhere).
#pragma once

#include <random>

#include "crf/chain.h"
#include "portable_random.h"

namespace coverbal::testing {

struct ChainProblem {
  crf::FrameMatrix unary;
  crf::ChainWeights chain;
};

inline ChainProblem random_chain_problem(int T, int K, std::mt19937& rng, double scale = 2.0) {
  normal_distribution<double> n(0.0, scale);
  ChainProblem p;
  p.unary.resize(T, K);
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < K; ++k) p.unary(t, k) = n(rng);
  p.chain = crf::ChainWeights::zeros(K);
  for (int j = 0; j < K; ++j) {
    p.chain.start[j] = n(rng);
    p.chain.end[j] = n(rng);
    for (int k = 0; k < K; ++k) p.chain.transition(j, k) = n(rng);
  }
  return p;
}

}  // namespace coverbal::testing
