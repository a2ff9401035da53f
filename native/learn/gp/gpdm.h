// SPDX-License-Identifier: GPL-3.0-or-later
// A trained GPDM (Wang, Fleet & Hertzmann, PAMI 2008): latent points X for the training frames, the
// latent -> pose GP mapping (RBF + bias + noise) with per-dimension scales W, and the latent dynamics GP
// (linear + RBF + noise) that shaped X during training.
//
// Training (GpdmModel::train): centre Y, drop constant dimensions, W from the inverse standard deviations,
// X by PCA (scaled so the first latent dimension has unit variance), then L-BFGS on the joint negative log
// posterior (GpdmObjective, or SparseGpdmObjective with inducing points when config.inducing_points > 0).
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
#include "learn/optim/lbfgs.h"
#include "learn/optim/objective.h"

namespace coverbal::gp {

struct GpdmConfig {
  int latent_dim = 9;                // Q (the paper's choice for the gesture manifold)
  double dynamics_weight = 1.0;      // lambda; 0 = GPLVM (no dynamics)
  bool balanced = false;             // balanced GPDM: lambda = D/Q (Urtasun et al. 2006), overrides dynamics_weight
  bool learn_scales = true;          // learn W
  bool mapping_bias = true;          // bias term in the mapping kernel
  int inducing_points = 0;           // 0 = dense GPDM; M > 0 = sparse (DTC) with M inducing points per GP
  int max_iterations = 300;          // L-BFGS iterations
  int max_evaluations = 1500;
  double gradient_tolerance = 1e-4;  // ||g||_inf <= tol * max(1, ||theta||_inf)
  double relative_decrease = 1e-7;   // stop when f fell less than this * |f| over the last window
  int relative_decrease_window = 5;  // iterations in that window (L-BFGS `past`)
  int lbfgs_history = 10;            // L-BFGS memory (s, y) pairs
  // Dense only: W in closed form given X and the kernel (profiled out, see GpdmObjectiveOptions).
  bool profile_scales = false;
  // Dense only: > 1 first trains on every k-th frame of each sequence (plus its last frame), from the
  // same PCA start, then interpolates its latent points linearly in time to all frames and refines with
  // the full objective from there (mapping kernel and W carried over, dynamics kernel restarted). Both
  // stages use the same stopping rules.
  int warm_start_stride = 0;
  int warm_start_iterations = 0;     // iteration cap of the warm start stage (0 = max_iterations)
  // Dense only: keep the mapping RBF inverse width at 1 (the PCA start has unit variance on its first
  // latent axis), which removes the X -> cX scale degeneracy of the posterior (see GpdmObjectiveOptions).
  bool fix_latent_scale = false;
  // Dense only: > 0 fixes the mapping's signal-to-noise ratio: RBF variance 1, noise precision this
  // (noise sd 1/sqrt(snr) of the RBF amplitude, per W-scaled dimension); 0 learns both.
  double mapping_snr = 0;
  // Dense only: keep the dynamics kernel at its start (RBF 0.2, width 1, linear 1, noise precision 100).
  bool fix_dynamics_kernel = false;
  int blas_threads = 2;              // OpenBLAS threads (0 = library default / OPENBLAS_NUM_THREADS)
  // Dimensions whose standard deviation is below this are not modelled (predicted as their mean), like
  // constant ones. Pose vectors have near-static joints (sd ~0.002 rad) whose learned w would otherwise
  // grow to ~1/sd and dominate projection; 0 keeps every non-constant dimension. 0.02 (rad) measured on
  // the ZEGGS takes: held-out projection error 0.190 -> 0.126 rad at 3000 frames, 0.056 -> 0.045 at 1000
  // (docs/gpdm.md); not the default because the model pipeline's synthetic takes carry label signal in
  // such dimensions (test_model_pipeline fails with 0.02).
  double min_dimension_sd = 0.0;
  // Held-out early stopping, used when train() is given validation poses (frames not in Y). Every
  // validation_interval iterations (and at the start) the current model projects each held-out pose
  // (least squares, validation_projection_iterations L-BFGS steps from the nearest reconstruction) and
  // measures the RMS reconstruction error over all pose dimensions (the unmodelled ones too: their error
  // is the same at every check), in pose units, on max(1, blas_threads) threads. Training stops after
  // validation_patience checks without a relative improvement of validation_min_improvement on the best
  // check, and returns the parameters of the best check, also when a cap, a tolerance or the caller's
  // callback ends the run (the last point is checked then); a cancel returns the lowest-objective point.
  // Only the full-data stage is checked (not the warm start). Why: the posterior keeps falling slowly while
  // the mapping moves towards interpolating the training poses, and the held-out error rises again
  // (docs/gpdm.md, "Convergence"), so the objective's own tolerances stop too late or never.
  int validation_interval = 10;
  int validation_patience = 5;
  double validation_min_improvement = 1e-3;
  int validation_projection_iterations = 30;
  void check() const;                // throws std::invalid_argument
};

// One held-out check of early stopping.
struct ValidationCheck {
  int iteration = 0;     // full-data L-BFGS iteration (0 = the start)
  double seconds = 0;    // since train() began
  double objective = 0;  // negative log posterior at that iteration
  double rms = 0;        // held-out reconstruction RMS, pose units
};

struct GpdmTrainingReport {
  int iterations = 0;
  int evaluations = 0;
  double initial_value = 0, final_value = 0;
  double seconds = 0;
  bool converged = false, cancelled = false;
  std::string stop_reason;
  std::size_t buffer_bytes = 0;  // objective work buffers
  std::vector<optim::IterationLog> log;  // the full-data stage (after the warm start, if any)
  // Warm start stage (warm_start_stride > 1), zero otherwise.
  int warm_start_frames = 0, warm_start_iterations = 0, warm_start_evaluations = 0;
  double warm_start_seconds = 0;
  // Held-out early stopping (validation poses given), empty / -1 otherwise.
  std::vector<ValidationCheck> validation;
  int best_validation_iteration = -1;   // the iteration whose parameters were returned
  double best_validation_rms = 0;
  bool early_stopped = false;           // stopped by the patience rule (not a cap, tolerance or cancel)
  double validation_seconds = 0;        // time spent in the checks
};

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

  // validation_poses: [M][D] held-out poses for early stopping (see GpdmConfig), or empty for none.
  static GpdmModel train(const Eigen::MatrixXd& Y, const std::vector<int>& sequence_lengths, const GpdmConfig& config,
                         const optim::IterationCallback& on_iteration = {}, const Progress& progress = {},
                         GpdmTrainingReport* report = nullptr,
                         const Eigen::MatrixXd& validation_poses = Eigen::MatrixXd());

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

  // Named arrays + scalars (as 1x1 arrays) for the model file; from_arrays inverts it exactly.
  std::map<std::string, Eigen::MatrixXd> arrays() const;
  static GpdmModel from_arrays(const std::map<std::string, Eigen::MatrixXd>& arrays);

  // Recomputes support/alpha/variance_matrix/fitted for a dense model from Y [N][D] (train calls it).
  void prepare_dense(const Eigen::MatrixXd& Y);
  // Same for the sparse (DTC) model with inducing points `inducing`.
  void prepare_sparse(const Eigen::MatrixXd& Y);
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

// First Q principal-component scores of the centred Y, scaled so column 0 has unit variance. [N][Q]
Eigen::MatrixXd pca_latent(const Eigen::MatrixXd& Y_centred, Eigen::Index q);

}  // namespace coverbal::gp
