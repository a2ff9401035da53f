// SPDX-License-Identifier: GPL-3.0-or-later
// Second-order latent predictors: hyperparameter objective gradient vs finite differences; forward and
// backward one-step predictions on a known dynamical system (a damped rotation) beat constant velocity;
// training triples follow the sequence boundaries; arrays round trip.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "learn/gp/latent_predictor.h"
#include "learn/optim/lbfgs.h"
#include "portable_random.h"

using namespace coverbal;
using namespace coverbal::gp;

namespace {

// x_{t+1} = R(x_t) with a nonlinear radius correction: a limit cycle in 2-D lifted to Q = 3.
Eigen::MatrixXd limit_cycle(int n, double r0, double phase) {
  Eigen::MatrixXd X(n, 3);
  double r = r0, a = phase;
  for (int t = 0; t < n; ++t) {
    X.row(t) << r * std::cos(a), r * std::sin(a), 0.3 * std::sin(2 * a);
    a += 0.15 + 0.05 * r;   // angular speed depends on the radius (nonlinear)
    r += 0.1 * (1.0 - r);   // relaxes to the unit circle
  }
  return X;
}

}  // namespace

TEST(LatentPredictor, HyperparameterGradientMatchesFiniteDifferences) {
  std::mt19937 rng(9);
  coverbal::testing::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd U(25, 4), T(25, 2);
  for (Eigen::Index i = 0; i < U.size(); ++i) U.data()[i] = g(rng);
  for (Eigen::Index i = 0; i < T.size(); ++i) T.data()[i] = g(rng);
  Kernel k;
  k.has_linear = true;
  k.has_bias = true;
  k.bias = 0.2;
  k.linear_variance = 0.5;
  k.noise_precision = 5;
  GpRegressionObjective objective(U, T, k);
  const Eigen::VectorXd theta = k.log_params();
  Eigen::VectorXd grad(theta.size());
  objective.evaluate(theta, grad);
  const Eigen::VectorXd fd = optim::finite_difference_gradient(objective, theta, 1e-6);
  EXPECT_LT((grad - fd).norm() / fd.norm(), 1e-4) << grad.transpose() << " vs " << fd.transpose();
}

TEST(LatentPredictor, TriplesRespectSequenceBoundaries) {
  Eigen::MatrixXd X(7, 1);
  X << 0, 1, 2, 3, 10, 11, 12;
  Eigen::MatrixXd A, B, T;
  SecondOrderPredictor::training_triples(X, {4, 3}, PredictorDirection::kForward, A, B, T);
  ASSERT_EQ(A.rows(), 3);
  EXPECT_EQ(A(0, 0), 0);
  EXPECT_EQ(B(0, 0), 1);
  EXPECT_EQ(T(0, 0), 2);
  EXPECT_EQ(T(1, 0), 3);
  EXPECT_EQ(A(2, 0), 10);  // never (2, 3) -> 10 across the boundary
  EXPECT_EQ(T(2, 0), 12);
  SecondOrderPredictor::training_triples(X, {4, 3}, PredictorDirection::kBackward, A, B, T);
  ASSERT_EQ(A.rows(), 3);
  for (Eigen::Index i = 0; i < 3; ++i) {
    EXPECT_EQ(A(i, 0) - B(i, 0), 1);  // a = x_{t+2}, b = x_{t+1}
    EXPECT_EQ(B(i, 0) - T(i, 0), 1);
  }
}

TEST(LatentPredictor, ForwardAndBackwardBeatConstantVelocityOnHeldOutTake) {
  const Eigen::MatrixXd take1 = limit_cycle(120, 0.5, 0.0), take2 = limit_cycle(100, 1.6, 1.0);
  Eigen::MatrixXd X(220, 3);
  X << take1, take2;
  const std::vector<int> lengths{120, 100};
  const SecondOrderPredictor forward = SecondOrderPredictor::train(X, lengths, PredictorDirection::kForward);
  const SecondOrderPredictor backward = SecondOrderPredictor::train(X, lengths, PredictorDirection::kBackward);
  const Eigen::MatrixXd test = limit_cycle(60, 1.2, 2.0);  // unseen take
  double err_f = 0, err_b = 0, err_cv = 0;
  for (Eigen::Index t = 2; t < test.rows(); ++t) {
    const Eigen::VectorXd a = test.row(t - 2).transpose(), b = test.row(t - 1).transpose(), x = test.row(t).transpose();
    err_f += (forward.predict(a, b) - x).squaredNorm();
    err_cv += (2 * b - a - x).squaredNorm();
    const Eigen::VectorXd xb = test.row(t - 2).transpose();  // x_s from x_{s+2}, x_{s+1}
    err_b += (backward.predict(test.row(t).transpose(), test.row(t - 1).transpose()) - xb).squaredNorm();
  }
  std::cout << "one-step rms: forward " << std::sqrt(err_f / 58) << ", backward " << std::sqrt(err_b / 58)
            << ", constant velocity " << std::sqrt(err_cv / 58) << "\n";
  EXPECT_LT(err_f, 0.25 * err_cv);
  EXPECT_LT(err_b, 0.25 * err_cv);

  const SecondOrderPredictor r = SecondOrderPredictor::from_arrays(forward.arrays("forward."), "forward.");
  const Eigen::VectorXd a = test.row(3).transpose(), b = test.row(4).transpose();
  EXPECT_EQ((r.predict(a, b) - forward.predict(a, b)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(r.direction, PredictorDirection::kForward);
  EXPECT_THROW(SecondOrderPredictor::from_arrays(forward.arrays("forward."), "backward."), std::invalid_argument);
}

TEST(LatentPredictor, SubsamplesLargeTrainingSets) {
  Eigen::MatrixXd X = limit_cycle(400, 0.8, 0.0);
  PredictorConfig config;
  config.max_training_pairs = 100;
  const SecondOrderPredictor f = SecondOrderPredictor::train(X, {400}, PredictorDirection::kForward, config);
  EXPECT_EQ(f.inputs.rows(), 100);
  const Eigen::VectorXd a = X.row(200).transpose(), b = X.row(201).transpose();
  EXPECT_LT((f.predict(a, b) - X.row(202).transpose()).norm(), 0.1 * (X.row(202) - X.row(201)).norm());
}

// predict() keeps |U_p|^2, U^T W and 1^T W: the same prediction as the kernel's own b + k(u, U) W, with and without
// the linear and bias terms, far from the data and near it.
TEST(LatentPredictor, PredictionEqualsTheKernelFormula) {
  const Eigen::MatrixXd X = limit_cycle(150, 0.7, 0.3);
  SecondOrderPredictor f = SecondOrderPredictor::train(X, {150}, PredictorDirection::kForward);
  for (int variant = 0; variant < 3; ++variant) {
    f.kernel.has_linear = variant != 1;
    f.kernel.has_bias = variant != 0;
    f.kernel.bias = 0.3;
    for (double scale : {0.0, 1.0, 5.0}) {
      const Eigen::VectorXd a = X.row(40).transpose() * (1 + scale), b = X.row(41).transpose() * (1 + scale);
      Eigen::MatrixXd u(1, 6);
      u << a.transpose(), b.transpose();
      const Eigen::VectorXd expected = b + (cross_kernel(f.kernel, u, f.inputs) * f.weights).transpose();
      EXPECT_LT((f.predict(a, b) - expected).cwiseAbs().maxCoeff(), 1e-12 * (1 + expected.cwiseAbs().maxCoeff()))
          << "variant " << variant << ", scale " << scale;
    }
  }
  SecondOrderPredictor unprepared;
  unprepared.inputs = f.inputs;
  unprepared.weights = f.weights;
  EXPECT_THROW(unprepared.predict(X.row(0).transpose(), X.row(1).transpose()), std::logic_error);
  unprepared.weights.conservativeResize(10, Eigen::NoChange);
  EXPECT_THROW(unprepared.prepare(), std::invalid_argument);
}
