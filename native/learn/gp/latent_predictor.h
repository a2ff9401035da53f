// SPDX-License-Identifier: GPL-3.0-or-later
// Second-order latent predictors for synthesis (Chiu & Marsella 2014, section 3.3):
//   forward  x_t = f(x_{t-2}, x_{t-1}),   backward  x_t = g(x_{t+2}, x_{t+1}),
// each a GP regression from the input u = [a, b] ([2Q]) to x_t ([Q]), trained on consecutive latent
// points inside each training sequence, with hyperparameters by maximum marginal likelihood.
//
//   x_t = b + h(u),  h ~ GP(0, k),  k = RBF + linear + noise (kernels.h)
// i.e. the GP models the step x_t - b on top of the "stay where you are" mean, so far from the data the
// prediction slows to a stop instead of falling back to the origin. Mean prediction:
//   f(a, b) = b + k(u, U) W,  W = K^{-1} (X_t - B)  [P][Q]
// predict() has the signature of synth::LatentPredictor (native/synth/latent_model.h), so a one-line
// adapter there can wrap it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/progress.h"
#include "learn/gp/kernels.h"
#include "learn/optim/lbfgs.h"
#include "learn/optim/objective.h"

namespace coverbal::gp {

// Negative log marginal likelihood of a multi-output GP regression with a shared kernel, over the log
// hyperparameters (the kernel's active ones):
//   F = c/2 log|K| + 1/2 tr(K^{-1} T T^T) + n c/2 log 2pi,  K = k(U, U) + I/noise,  U: [n][p], T: [n][c]
class GpRegressionObjective : public optim::Objective {
 public:
  GpRegressionObjective(Eigen::MatrixXd inputs, Eigen::MatrixXd targets, const Kernel& structure);
  Eigen::Index dimension() const override { return kernel_.active_count(); }
  double evaluate(const Eigen::VectorXd& log_theta, Eigen::VectorXd& grad) override;

 private:
  Eigen::MatrixXd U_, T_, K_, A_;
  Kernel kernel_;
};

enum class PredictorDirection { kForward, kBackward };

struct PredictorConfig {
  int max_training_pairs = 2000;  // evenly subsampled above this (dense GP regression is O(P^3))
  int max_iterations = 100;       // L-BFGS on the hyperparameters
};

class SecondOrderPredictor {
 public:
  PredictorDirection direction = PredictorDirection::kForward;
  Kernel kernel;
  Eigen::MatrixXd inputs;   // U [P][2Q]: rows [a, b]
  Eigen::MatrixXd weights;  // W [P][Q]

  // X: [N][Q] latent points, sequence_lengths summing to N. Needs at least one sequence of >= 3 frames.
  static SecondOrderPredictor train(const Eigen::MatrixXd& X, const std::vector<int>& sequence_lengths,
                                    PredictorDirection direction, const PredictorConfig& config = {},
                                    const Progress& progress = {});
  // Training triples (a, b, x_t) for the direction: A, B, T each [P][Q].
  static void training_triples(const Eigen::MatrixXd& X, const std::vector<int>& sequence_lengths,
                               PredictorDirection direction, Eigen::MatrixXd& A, Eigen::MatrixXd& B, Eigen::MatrixXd& T);

  // a, b: [Q] (forward: x_{t-2}, x_{t-1}; backward: x_{t+2}, x_{t+1}). Returns x_t [Q]. Computed as
  //   b + rbf(u, U)^T W + linear_variance (U^T W)^T u + bias 1^T W
  // with |U_p|^2, U^T W and 1^T W kept by prepare(): one pass over U for the distances, one over W, nothing
  // allocated but the result (the same numbers as b + k(u, U) W to rounding; test_gp_predictor).
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const;
  // Keeps what predict() reuses; train() and from_arrays() call it, and so must whoever changes inputs or weights.
  void prepare();
  Eigen::Index latent_dim() const { return weights.cols(); }

  // Named arrays under `prefix` (e.g. "forward.") for the model file.
  std::map<std::string, Eigen::MatrixXd> arrays(const std::string& prefix) const;
  static SecondOrderPredictor from_arrays(const std::map<std::string, Eigen::MatrixXd>& arrays,
                                          const std::string& prefix);

 private:
  Eigen::VectorXd input_norms_;       // [P] |U_p|^2
  Eigen::MatrixXd inputs_weights_;    // [2Q][Q] U^T W
  Eigen::RowVectorXd weight_sums_;    // [Q] 1^T W
};

}  // namespace coverbal::gp
