// SPDX-License-Identifier: GPL-3.0-or-later
// Training a GPDM (gpdm.h): centre Y, drop constant dimensions, W from the inverse standard deviations,
// X by PCA (pca.h, scaled so the first latent dimension has unit variance), then L-BFGS on the joint negative
// log posterior: GpdmObjective (dense), or SparseGpdmObjective with inducing points (GpdmConfig's size rule). Both go through one path: the objective over a parameter vector theta, and the
// way back from theta to a model (the prediction support set); a dense run may first warm-start on a strided
// subset of the frames, and held-out early stopping may pick the returned theta.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "common/progress.h"
#include "learn/gp/gpdm.h"
#include "learn/optim/early_stopping.h"
#include "learn/optim/lbfgs.h"

namespace coverbal::gp {

// Held-out early stopping, used when train_gpdm is given validation poses (frames not in Y). Every `interval`
// iterations (and at the start) the current model projects each held-out pose (least squares,
// projection_iterations L-BFGS steps from the nearest reconstruction) and measures the RMS reconstruction
// error over all pose dimensions (the unmodelled ones too: their error is the same at every check), in pose
// units, on max(1, blas_threads) threads. `rule` (optim::EarlyStopping) stops the run and picks the check
// whose parameters are returned, also when a cap, a tolerance or the caller's callback ends the run (the last
// point is checked then); a cancel returns the lowest-objective point. Only the full-data stage is checked
// (not the warm start). Why: the posterior keeps falling slowly while the mapping moves towards interpolating
// the training poses, and the held-out error rises again (docs/gpdm.md, "Convergence"), so the objective's own
// tolerances stop too late or never.
struct GpdmValidation {
  int interval = 10;
  optim::EarlyStoppingRule rule{5, 1e-3};
  int projection_iterations = 30;
};

struct GpdmConfig {
  static constexpr int kAutomaticSize = -1;
  static constexpr long kDenseFrameLimit = 2500;
  static constexpr int kSparseInducingPoints = 300;

  int latent_dim = 9;                // Q (the paper's choice for the gesture manifold)
  double dynamics_weight = 1.0;      // lambda; 0 = GPLVM (no dynamics)
  bool balanced = false;             // balanced GPDM: lambda = D/Q (Urtasun et al. 2006), overrides dynamics_weight
  bool learn_scales = true;          // learn W
  bool mapping_bias = true;          // bias term in the mapping kernel
  // 0 = dense GPDM; M > 0 = sparse (DTC) with M inducing points per GP; kAutomaticSize (the default): the size
  // rule, dense up to kDenseFrameLimit training frames (minutes of training, O(N^2) memory), beyond that sparse
  // with kSparseInducingPoints (time and memory bounded; docs/gpdm.md, "Sparse").
  int inducing_points = kAutomaticSize;
  // The optimiser: 300 iterations (5 evaluations each at most), ||g||_inf <= 1e-4 max(1, ||theta||_inf), or f
  // falling less than 1e-7 |f| over the last 5 iterations; 10 (s, y) pairs.
  optim::LbfgsParams lbfgs = default_lbfgs();
  // Dense only: W in closed form given X and the kernel (profiled out, see GpdmObjectiveOptions).
  bool profile_scales = false;
  // Dense only: > 1 first trains on every k-th frame of each sequence (plus its last frame), from the
  // same PCA start, then interpolates its latent points linearly in time to all frames and refines with
  // the full objective from there (mapping kernel and W carried over, dynamics kernel restarted). Both
  // stages use the same stopping rules.
  int warm_start_stride = 0;
  int warm_start_iterations = 0;     // iteration cap of the warm start stage (0 = lbfgs.max_iterations)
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
  GpdmValidation validation;         // held-out early stopping (when validation poses are given)

  static optim::LbfgsParams default_lbfgs() {
    optim::LbfgsParams p;
    p.max_iterations = 300;
    p.max_evaluations = 0;  // 5 per iteration
    p.gradient_tolerance = 1e-4;
    p.relative_decrease = 1e-7;
    p.past = 5;
    p.history = 10;
    return p;
  }
  void check() const;                // throws std::invalid_argument
  // Inducing points for N training frames: inducing_points, or the size rule's choice (0 = dense).
  int resolved_inducing_points(long frames) const {
    if (inducing_points != kAutomaticSize) return inducing_points;
    return frames > kDenseFrameLimit ? kSparseInducingPoints : 0;
  }
};

// One held-out check of early stopping.
struct ValidationCheck {
  int iteration = 0;     // full-data L-BFGS iteration (0 = the start)
  double seconds = 0;    // since train_gpdm began
  double objective = 0;  // negative log posterior at that iteration
  double rms = 0;        // held-out reconstruction RMS, pose units (inf: the model could not be built there)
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

// Trains on poses Y [N][D] made of consecutive sequences (sequence_lengths sum to N). on_iteration sees every
// full-data iteration (returning false stops there; with validation the best check is returned). progress
// spans the call; cancelling returns the lowest-objective point so far with report->cancelled set.
// validation_poses: [M][D] held-out poses for early stopping (see GpdmValidation), or empty for none.
// Throws std::invalid_argument on bad shapes or settings.
GpdmModel train_gpdm(const Eigen::MatrixXd& Y, const std::vector<int>& sequence_lengths, const GpdmConfig& config,
                     const optim::IterationCallback& on_iteration = {}, const Progress& progress = {},
                     GpdmTrainingReport* report = nullptr,
                     const Eigen::MatrixXd& validation_poses = Eigen::MatrixXd());

}  // namespace coverbal::gp
