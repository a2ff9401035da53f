// SPDX-License-Identifier: GPL-3.0-or-later
// The GPDM joint negative log posterior (Wang, Fleet & Hertzmann, PAMI 2008, eq. 16), dense path.
//
//   L = D/2 log|K_Y| + 1/2 tr(K_Y^{-1} Y W^2 Y^T) - N log|W| + ND/2 log 2pi          (mapping X -> Y)
//     + lambda [ Q/2 log|K_X| + 1/2 tr(K_X^{-1} X_out X_out^T) + Nd Q/2 log 2pi ]      (dynamics)
//     + sum_s 1/2 |x_first(s)|^2 + S Q/2 log 2pi                                       (first frame of each sequence)
//     + sum log beta_i + sum log alpha_i                                             (priors p(theta) ~ 1/theta)
//     + sum_k w_k^2 / (2 kappa^2)                                                    (prior on the scales W)
//
// Y: [N][D] centred poses; W = diag(w) [D]; X: [N][Q]. K_Y = k_map(X, X) + I/beta_3, K_X = k_dyn(X_in, X_in)
// + I/alpha_4 over the Nd = N - S pairs (x_{t-1} -> x_t) inside each training sequence (a sequence never
// predicts the next one's first frame). lambda = 1 is the GPDM; lambda = D/Q is the balanced GPDM of
// Urtasun et al. (CVPR 2006); lambda = 0 drops the dynamics (a GPLVM with the first-frame prior on all
// frames replaced by nothing: pure GPLVM likelihood + priors).
//
// Parameter vector theta (all positive quantities as logarithms):
//   [ X column-major (N*Q) | log map kernel (active params) | log dyn kernel (active params) | log w (D) ]
//
// Cost per evaluate: two Cholesky factorisations and two inverses (dpotrf + dpotri, ~2N^3/... flops
// together ~ 2 N^3), plus O(N^2 (D + Q)) BLAS-3 work and O(N^2) element-wise passes over the lower
// triangles. Memory: four N x N buffers (K and distances for each GP), allocated once.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "learn/gp/kernels.h"
#include "learn/optim/objective.h"

namespace coverbal::gp {

struct GpdmObjectiveOptions {
  double dynamics_weight = 1.0;     // lambda (see above); 0 disables the dynamics GP
  bool learn_scales = true;         // optimise W (else w = 1 fixed, no block in theta)
  double scale_prior_width = 1e3;   // kappa of the Gaussian prior on each w_k (the paper's 10^3)
  // W in closed form: for fixed X and kernel the mapping term is minimised over each w_k by
  //   w_k^2 = N / (y_k^T K_Y^{-1} y_k + 1/kappa^2)
  // so W is profiled out (no W block in theta; gradients w.r.t. the rest are the partial derivatives at
  // the optimal W, by the envelope theorem). Needs learn_scales. scales() gives W at the last evaluation.
  bool profile_scales = false;
  // Keep the mapping RBF inverse width beta_2 at its packed value (its gradient is reported as 0, so a
  // gradient method never moves it). The mapping term is invariant under X -> cX, beta_2 -> beta_2/c^2,
  // while the dynamics term falls by about Q Nd log(1/c) as the latent points shrink (its kernel
  // amplitudes and noise following c^2), so with a free beta_2 the posterior has no minimum: X drifts
  // towards 0 for ever. Fixing beta_2 fixes that gauge.
  bool fix_mapping_width = false;
  // Keep the mapping RBF variance beta_1 and noise precision beta_3 at their packed values (gradients
  // reported as 0), i.e. a fixed signal-to-noise ratio beta_1 beta_3. With both free (and W absorbing
  // the overall scale) the posterior keeps falling as the noise goes to 0 and the mapping interpolates
  // the training poses: a long, ill-conditioned descent that makes held-out poses worse.
  bool fix_mapping_snr = false;
  // Keep every dynamics hyperparameter at its packed value (gradients reported as 0).
  bool fix_dynamics_kernel = false;
};

// The closed-form scale of one pose dimension y (profile_scales): the w minimising the mapping term for
// fixed X and kernel, w^2 = n / (y^T K_Y^-1 y + prior) with prior = 1/kappa^2.
inline double profiled_scale(Eigen::Index n, double y_Kinv_y, double prior) {
  return std::sqrt(static_cast<double>(n) / (std::max(y_Kinv_y, 0.0) + prior));
}

// Index ranges of the blocks in theta.
struct GpdmLayout {
  Eigen::Index n = 0, q = 0, d = 0;
  Eigen::Index map_offset = 0, map_count = 0;
  Eigen::Index dyn_offset = 0, dyn_count = 0;
  Eigen::Index w_offset = 0, w_count = 0;
  Eigen::Index size = 0;
};

// The pieces of the objective at the last evaluation (for logs and tests).
struct GpdmTerms {
  double mapping = 0;   // mapping negative log likelihood incl. -N log|W| and 2pi constants
  double dynamics = 0;  // lambda * dynamics negative log likelihood
  double first_frames = 0;
  double priors = 0;
};

// Which frames are chained: in_index[i] -> out_index[i] are consecutive frames of one sequence.
struct DynamicsPairs {
  std::vector<Eigen::Index> in_index, out_index, first_index;
};
// sequence_lengths must sum to N and be >= 1 each.
DynamicsPairs make_dynamics_pairs(const std::vector<int>& sequence_lengths, Eigen::Index n);

// The dynamics' first-frame prior, x_f ~ N(0, I) for the first frame f of each sequence (pairs.first_index), in
// both GPDM objectives: returns sum_f |x_f|^2 / 2 + Q/2 log 2 pi and adds its gradient x_f to the rows of dX.
// X, dX: [N][Q].
double first_frame_prior(const Eigen::MatrixXd& X, const DynamicsPairs& pairs, Eigen::MatrixXd& dX);

class GpdmObjective : public optim::Objective {
 public:
  // Y: [N][D] (already centred); map_kernel / dyn_kernel give the structure (which terms exist) and are the
  // values used by pack() defaults.
  GpdmObjective(Eigen::MatrixXd Y, const std::vector<int>& sequence_lengths, Eigen::Index latent_dim,
                const Kernel& map_kernel, const Kernel& dyn_kernel, GpdmObjectiveOptions options = {});

  Eigen::Index dimension() const override { return layout_.size; }
  double evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd& grad) override;

  const GpdmLayout& layout() const { return layout_; }
  Eigen::VectorXd pack(const Eigen::MatrixXd& X, const Kernel& map_kernel, const Kernel& dyn_kernel,
                       const Eigen::VectorXd& w) const;
  // Writes the blocks of theta into the outputs (kernel structure taken from the constructor's kernels).
  void unpack(const Eigen::VectorXd& theta, Eigen::MatrixXd& X, Kernel& map_kernel, Kernel& dyn_kernel,
              Eigen::VectorXd& w) const;
  const GpdmTerms& last_terms() const { return terms_; }
  const DynamicsPairs& pairs() const { return pairs_; }
  // W at the last evaluation (the profiled optimum with profile_scales, else the unpacked value).
  const Eigen::VectorXd& scales() const { return w_; }
  // Bytes held in work buffers (O(N^2)).
  std::size_t buffer_bytes() const;

 private:
  // Mapping GP: returns its term, adds dL/dX into dX_, dL/dlog theta_map and dL/dlog w into grad.
  double mapping_term(Eigen::VectorXd& grad);
  double dynamics_term(Eigen::VectorXd& grad);

  Eigen::MatrixXd Y_;  // [N][D]
  GpdmLayout layout_;
  Kernel map_kernel_, dyn_kernel_;
  GpdmObjectiveOptions options_;
  DynamicsPairs pairs_;
  GpdmTerms terms_;
  // Current point, unpacked: X [N][Q], w [D]
  Eigen::MatrixXd X_;
  Eigen::VectorXd w_;
  // Work buffers, allocated once. K*: kernel -> Cholesky -> inverse -> dL/dK (lower triangles);
  // R*: squared distances -> dL/dK .* K_rbf (lower triangles).
  Eigen::MatrixXd Ky_, Ry_, Kx_, Rx_;
  Eigen::MatrixXd Yw_, Ay_;          // [N][D]: Y W and K_Y^{-1} Y W
  Eigen::MatrixXd Xaug_, Py_;        // [N][Q+1] = [X 1], (G .* K_rbf) [X 1]
  Eigen::MatrixXd Xin_, Xout_, Ax_;  // [Nd][Q]: x_{t-1}, x_t, K_X^{-1} X_out
  Eigen::MatrixXd XinAug_, Px_;      // [Nd][Q+1]: [X_in 1], (G .* K_rbf) [X_in 1]
  Eigen::MatrixXd Gx_in_, dXin_;     // [Nd][Q]: G X_in, dL/dX_in
  Eigen::VectorXd diag_;             // [max(N, Nd)] squared norms
  Eigen::MatrixXd dX_;               // [N][Q]
};

}  // namespace coverbal::gp
