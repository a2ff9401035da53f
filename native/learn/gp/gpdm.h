// SPDX-License-Identifier: GPL-3.0-or-later
// A trained GPDM (Wang, Fleet & Hertzmann, PAMI 2008): latent points X for the training frames, the
// latent -> pose GP mapping (RBF + bias + noise) with per-dimension scales W, and the latent dynamics GP
// (linear + RBF + noise) that shaped X during training.
//
// Training is train_gpdm (gpdm_train.h); the file layout of a model is arrays() (gpdm_arrays.cpp).
//
// Prediction uses a "support set" form shared by the dense and sparse models:
//   mean(x)_d     = mean_d + (k(x, S) alpha)_d / w_d                         S: [M][Q], alpha: [M][D']
//   variance(x)_d = (k(x, x) + 1/beta_3 - k(x, S) V k(S, x)) / w_d^2          V: [M][M]
// dense: S = X, alpha = K_Y^{-1} Y W, V = K_Y^{-1}; sparse (DTC, Quinonero-Candela & Rasmussen 2005):
// S = inducing points Z, alpha = A^{-1} K_ZX Y W, V = K_ZZ^{-1} - A^{-1}/beta_3, A = K_ZZ/beta_3 + K_ZX K_XZ.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/progress.h"
#include "learn/gp/kernels.h"
#include "learn/optim/objective.h"

namespace coverbal::gp {

class GpdmModel {
 public:
  // ---- learned quantities (all public so a serializer can write them; see arrays()) ----
  Eigen::VectorXd mean;                // [D] pose mean
  Eigen::VectorXd scales;              // [D] w (1 for constant dimensions)
  std::vector<int> active_dims;        // dimensions the GP models (non-constant), indices into [0, D)
  Eigen::MatrixXd X;                   // [N][Q] latent points of the training frames
  std::vector<int> sequence_lengths;   // training sequences, in order, summing to N
  Kernel mapping, dynamics;
  Eigen::MatrixXd inducing;            // [M][Q] mapping inducing points (sparse model), else empty
  Eigen::MatrixXd inducing_dynamics;   // [M][Q] dynamics inducing points (sparse model), else empty
  // ---- derived for prediction (written by train, stored by arrays()) ----
  Eigen::MatrixXd support;             // S [M][Q]
  Eigen::MatrixXd alpha;               // [M][D'] with D' = active_dims.size()
  Eigen::MatrixXd variance_matrix;     // V [M][M]
  Eigen::MatrixXd fitted;              // [N][D] mean(X): reconstructions of the training frames

  Eigen::Index latent_dim() const { return X.cols(); }
  Eigen::Index pose_dim() const { return mean.size(); }
  // Xs: [M][Q] -> [M][D] GP mean poses.
  Eigen::MatrixXd predict_mean(const Eigen::MatrixXd& Xs) const;
  // Xs: [M][Q] -> [M][D] predictive variance per pose dimension (0 for constant dimensions).
  Eigen::MatrixXd predict_variance(const Eigen::MatrixXd& Xs) const;
  // The latent point that best explains pose y [D], by L-BFGS from the training latent point whose
  // reconstruction is nearest to y (W-scaled distance). Default: least squares |W(y - mean(x))|^2 / 2.
  // With use_variance: the full -log p(y | x) = |W(y - mean(x))|^2/(2 s2(x)) + D'/2 log s2(x); note that
  // for a pose off the training manifold this prefers latent points far from the data (where s2 is large
  // and the mean falls back to the bias), so least squares is the default for reconstruction.
  Eigen::VectorXd project(const Eigen::VectorXd& y, int max_iterations = 100, bool use_variance = false) const;
  // Projects every row of Ys [M][D] -> [M][Q] (rows split over `threads` std::threads).
  Eigen::MatrixXd project_all(const Eigen::MatrixXd& Ys, int max_iterations = 100, bool use_variance = false,
                              int threads = 1) const;
  // RMS over all entries of Ys [M][D] - predict_mean(project_all(Ys)): the held-out reconstruction error.
  double reconstruction_rms(const Eigen::MatrixXd& Ys, int max_iterations = 100, int threads = 1) const;

  // Named arrays + scalars (as 1x1 arrays) for the model file; from_arrays inverts it exactly (gpdm_arrays.cpp).
  std::map<std::string, Eigen::MatrixXd> arrays() const;
  static GpdmModel from_arrays(const std::map<std::string, Eigen::MatrixXd>& arrays);

  // Recomputes support/alpha/variance_matrix/fitted for a dense model from Y [N][D].
  void prepare_dense(const Eigen::MatrixXd& Y);
  // Same for the sparse (DTC) model with inducing points `inducing`.
  void prepare_sparse(const Eigen::MatrixXd& Y);
  // The dense support set from Ya = active_columns(Y) [N][D']: alpha = K_Y^-1 Ya W and `fitted`, plus
  // V = K_Y^-1 when with_variance (least-squares projection needs means only). profile_prior >= 0 first sets
  // W to its closed form given X and the kernel (profiled_scale, as GpdmObjective does with profile_scales).
  // Throws std::runtime_error when K_Y is not positive definite.
  void prepare_dense_support(const Eigen::MatrixXd& Ya, double profile_prior, bool with_variance);
  // Centred active columns of poses Y [N][D] -> [N][D'] (unscaled).
  Eigen::MatrixXd active_columns(const Eigen::MatrixXd& Y) const;
  // Sets W on the active dimensions from w [D'] and 1 on the others.
  void set_active_scales(const Eigen::VectorXd& w);
};

// Projection objective over x [Q], for GpdmModel::project, r = W(y - mean) - alpha^T k(S, x):
//   least squares:   f(x) = |r|^2 / 2
//   use_variance:    f(x) = |r|^2 / (2 s2(x)) + D'/2 log s2(x)   (-log p(y | x) up to constants),
//                    s2 = k(x,x) + 1/beta_3 - k^T V k
class ProjectionObjective : public optim::Objective {
 public:
  // y: [D]; keeps a reference to model.
  ProjectionObjective(const GpdmModel& model, const Eigen::VectorXd& y, bool use_variance = false);
  Eigen::Index dimension() const override { return m_.support.cols(); }
  double evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& grad) override;

 private:
  const GpdmModel& m_;
  Eigen::VectorXd yhat_;  // [D'] W (y - mean) on the active dimensions
  bool use_variance_ = false;
};

// Latent-trajectory smoothness: lengths |x_t - x_{t-1}| of consecutive steps inside each sequence.
struct StepStatistics {
  double mean = 0, median = 0, p95 = 0, max = 0;
  // mean |x_{t+1} - 2 x_t + x_{t-1}| / mean step: how much the path bends (0 for a straight line).
  double mean_acceleration_ratio = 0;
};
StepStatistics step_statistics(const Eigen::MatrixXd& X, const std::vector<int>& sequence_lengths);

}  // namespace coverbal::gp
