// SPDX-License-Identifier: GPL-3.0-or-later
// CrfObjective: gradient against central finite differences, and the likelihood against brute force.
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "crf/objective.h"
#include "learn/optim/lbfgs.h"
#include "portable_random.h"

using namespace coverbal::crf;

namespace {

struct Data {
  ObservationMap map;
  std::vector<CrfSequence> sequences;
};

Data make_random_data(const ObservationConfig& config, int K, std::vector<int> lengths, int D, std::mt19937& rng) {
  coverbal::testing::normal_distribution<double> n(0.0, 1.0);
  coverbal::testing::uniform_int_distribution<int> label(0, K - 1);
  std::vector<Eigen::MatrixXd> raw;
  for (int T : lengths) {
    Eigen::MatrixXd x(T, D);
    for (int t = 0; t < T; ++t)
      for (int d = 0; d < D; ++d) x(t, d) = n(rng);
    raw.push_back(x);
  }
  Data data;
  data.map = ObservationMap::fit(config, raw);
  for (const auto& x : raw) {
    CrfSequence s;
    s.base = data.map.expand(x);
    for (Eigen::Index t = 0; t < x.rows(); ++t) s.labels.push_back(label(rng));
    data.sequences.push_back(s);
  }
  return data;
}

Eigen::VectorXd random_point(Eigen::Index n, std::mt19937& rng, double scale) {
  coverbal::testing::normal_distribution<double> d(0.0, scale);
  Eigen::VectorXd x(n);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = d(rng);
  return x;
}

}  // namespace

TEST(CrfObjective, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  struct Case {
    ObservationConfig config;
    int K;
    bool transitions;
  };
  std::vector<Case> cases;
  {
    ObservationConfig c;
    c.context = 1;
    c.lag = 0;
    c.bins = 3;
    cases.push_back({c, 2, true});
    c.lag = 2;  // lagged window reaching past the start of short sequences (clamped edges)
    cases.push_back({c, 3, true});
    c.context = 0;
    c.deltas = false;
    c.lag = -1;
    cases.push_back({c, 4, true});
    c.context = 2;
    c.values = true;
    c.bins = 0;
    cases.push_back({c, 2, false});
  }
  for (const auto& c : cases) {
    Data data = make_random_data(c.config, c.K, {1, 2, 5, 9}, 2, rng);
    for (double l2 : {0.0, 0.3}) {
      CrfObjective objective(data.map, c.K, data.sequences, l2, c.transitions);
      const Eigen::VectorXd x = random_point(objective.dimension(), rng, 0.5);
      Eigen::VectorXd grad(objective.dimension());
      objective.evaluate(x, grad);
      const Eigen::VectorXd fd = coverbal::optim::finite_difference_gradient(objective, x, 1e-6);
      const double err = (grad - fd).lpNorm<Eigen::Infinity>();
      EXPECT_LT(err, 1e-7 * std::max(1.0, fd.lpNorm<Eigen::Infinity>()))
          << "K=" << c.K << " context=" << c.config.context << " lag=" << c.config.lag << " l2=" << l2
          << " transitions=" << c.transitions << " n=" << objective.dimension();
    }
  }
}

TEST(CrfObjective, ValueIsMeanNegativeLogLikelihoodByEnumeration) {
  // Tiny problem: p(y|x) by enumerating all K^T paths through the model's unary scores.
  std::mt19937 rng(11);
  ObservationConfig config;
  config.context = 1;
  config.bins = 2;
  const int K = 3;
  Data data = make_random_data(config, K, {4, 3}, 2, rng);
  const double l2 = 0.1;
  CrfObjective objective(data.map, K, data.sequences, l2);
  const Eigen::VectorXd x = random_point(objective.dimension(), rng, 0.7);
  CrfModel model;
  model.label_names = {"a", "b", "c"};
  model.observations = data.map;
  objective.unpack(x, model);
  double nll = 0;
  int frames = 0;
  for (const auto& s : data.sequences) {
    FrameMatrix unary;
    data.map.unary_scores(s.base, model.state_weights, unary);
    const int T = static_cast<int>(unary.rows());
    frames += T;
    int paths = 1;
    for (int t = 0; t < T; ++t) paths *= K;
    double z = 0;
    std::vector<int> y(static_cast<size_t>(T));
    for (int code = 0; code < paths; ++code) {
      int c = code;
      for (int t = 0; t < T; ++t, c /= K) y[static_cast<size_t>(t)] = c % K;
      z += std::exp(path_score(unary, model.chain, y));
    }
    nll += std::log(z) - path_score(unary, model.chain, s.labels);
  }
  Eigen::VectorXd grad(objective.dimension());
  const double f = objective.evaluate(x, grad);
  EXPECT_NEAR(f, nll / frames + 0.5 * l2 * x.squaredNorm(), 1e-10);
  EXPECT_NEAR(objective.mean_negative_log_likelihood(x), nll / frames, 1e-10);
}

TEST(CrfObjective, RejectsBadData) {
  std::mt19937 rng(3);
  ObservationConfig config;
  Data data = make_random_data(config, 2, {3}, 2, rng);
  data.sequences[0].labels[1] = 2;
  EXPECT_THROW(CrfObjective(data.map, 2, data.sequences, 0.1), std::invalid_argument);
  data.sequences[0].labels.pop_back();
  EXPECT_THROW(CrfObjective(data.map, 3, data.sequences, 0.1), std::invalid_argument);
  std::vector<CrfSequence> none;
  EXPECT_THROW(CrfObjective(data.map, 2, none, 0.1), std::invalid_argument);
}
