// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/gpdm_objective.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <thread>
#include <vector>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "learn/gp/linalg.h"

namespace coverbal::gp {

namespace {

constexpr double kLog2Pi = 1.8378770664093453;
constexpr int kMaxThreads = 8;

// Runs body(j_begin, j_end, thread) over column ranges of the lower triangle of an n x n matrix, split so
// each thread gets about the same number of elements (column j holds n - j). The element-wise passes
// (one exp per pair) are ~10-20% of an evaluation single-threaded; the BLAS calls already use all cores.
template <class Body>
void for_lower_columns(Eigen::Index n, const Body& body) {
  const int threads = std::clamp(blas_threads(), 1, kMaxThreads);
  if (threads == 1 || n < 256) {
    body(0, n, 0);
    return;
  }
  std::vector<Eigen::Index> cut(static_cast<size_t>(threads) + 1, n);
  cut[0] = 0;
  const double total = 0.5 * static_cast<double>(n) * static_cast<double>(n + 1);
  for (int t = 1; t < threads; ++t) {
    // elements in columns [0, j) = total - (n - j)(n - j + 1)/2 ~ t/threads * total
    const double remaining = total * (1.0 - static_cast<double>(t) / threads);
    cut[static_cast<size_t>(t)] = n - static_cast<Eigen::Index>(std::sqrt(2.0 * remaining));
  }
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t)
    pool.emplace_back([&, t] { body(cut[static_cast<size_t>(t)], cut[static_cast<size_t>(t) + 1], t); });
  body(cut[0], cut[1], 0);
  for (auto& th : pool) th.join();
}

// Work buffers of one dense GP term over n training inputs with c output columns.
struct DenseGpBuffers {
  Eigen::MatrixXd& K;     // [n][n] lower: kernel -> Cholesky -> inverse -> G = dF/dK
  Eigen::MatrixXd& R;     // [n][n] lower: squared distances -> G .* K_rbf
  Eigen::MatrixXd& A;     // [n][c]: K^{-1} T on return
  Eigen::MatrixXd& Xaug;  // [n][Q+1] = [Xs 1]
  Eigen::MatrixXd& P1;    // [n][Q+1] = (G .* K_rbf) [Xs 1]
  Eigen::MatrixXd* P2;    // [n][Q] = G Xs (linear kernel only)
  Eigen::VectorXd& diag;  // [>= n] |x_i|^2
};

// F = weight * ( c/2 log|K| + 1/2 tr(K^{-1} T T^T) + n c/2 log 2pi ),  K = k(Xs, Xs) + I/noise.
//   dF/dK = G = weight/2 (c K^{-1} - A A^T),  A = K^{-1} T;   dF/dT = weight A.
//   dF/dx_i = 2 sum_j G_ij dk(x_i, x_j)/dx_i = -2 gamma (rowsum(M)_i x_i - (M Xs)_i) + 2 linear (G Xs)_i,
//   with M = G .* K_rbf (both symmetric, only lower triangles touched).
// Writes dXs (set, not added), dlog (set; KernelParam order). Returns +inf if K is not positive definite.
// profile_w (optional): T holds the unscaled columns y_k and the term is evaluated for T W with the column
// scales w_k^2 = n / (y_k^T K^{-1} y_k + profile_prior) written into *profile_w (W profiled out).
double dense_gp_term(const Kernel& k, const Eigen::MatrixXd& Xs, const Eigen::MatrixXd& T, double weight,
                     DenseGpBuffers& b, Eigen::MatrixXd& dXs, Eigen::VectorXd& dlog,
                     Eigen::VectorXd* profile_w = nullptr, double profile_prior = 0.0) {
  const Eigen::Index n = Xs.rows(), q = Xs.cols(), c = T.cols();
  const double var = k.rbf_variance, gamma = k.rbf_inverse_width, lin = k.has_linear ? k.linear_variance : 0.0,
               bias = k.has_bias ? k.bias : 0.0, noise = 1.0 / k.noise_precision;
  // Gram matrix X X^T (dsyrk, lower) -> squared distances R and the kernel K in one pass.
  syrk_lower(1.0, Xs, 0.0, b.K);
  for (Eigen::Index i = 0; i < n; ++i) b.diag[i] = b.K(i, i);
  for_lower_columns(n, [&](Eigen::Index j0, Eigen::Index j1, int) {
    for (Eigen::Index j = j0; j < j1; ++j) {
      const double dj = b.diag[j];
      double* kc = &b.K(0, j);
      double* rc = &b.R(0, j);
      for (Eigen::Index i = j; i < n; ++i) {
        const double g = kc[i];
        const double r2 = std::max(0.0, b.diag[i] + dj - 2.0 * g);
        rc[i] = r2;
        kc[i] = var * std::exp(-0.5 * gamma * r2) + lin * g + bias;
      }
      kc[j] += noise;
    }
  });
  if (!cholesky_lower(b.K)) return std::numeric_limits<double>::infinity();
  const double log_det = log_det_from_cholesky(b.K);
  b.A = T;
  cholesky_solve(b.K, b.A);
  double quad = 0;
  if (profile_w) {
    for (Eigen::Index j = 0; j < c; ++j) {
      const double a = T.col(j).dot(b.A.col(j));
      const double w = profiled_scale(n, a, profile_prior);
      (*profile_w)[j] = w;
      b.A.col(j) *= w;
      quad += w * w * a;
    }
  } else {
    quad = T.cwiseProduct(b.A).sum();
  }
  const double value =
      weight * (0.5 * static_cast<double>(c) * log_det + 0.5 * quad + 0.5 * static_cast<double>(n * c) * kLog2Pi);
  if (!inverse_from_cholesky(b.K)) return std::numeric_limits<double>::infinity();
  // G = weight/2 (c K^{-1} - A A^T), in place over lower(K^{-1}).
  syrk_lower(-0.5 * weight, b.A, 0.5 * weight * static_cast<double>(c), b.K);

  // Per-thread partial sums: [thread][5] = sum M, sum M r2, sum G, sum G gram, trace G (full matrices).
  std::array<std::array<double, 5>, kMaxThreads> partial{};
  for_lower_columns(n, [&](Eigen::Index j0, Eigen::Index j1, int t) {
    double sum_m = 0, sum_mr = 0, sum_g = 0, sum_g_gram = 0, trace_g = 0;
    for (Eigen::Index j = j0; j < j1; ++j) {
      const double dj = b.diag[j];
      double* gc = &b.K(0, j);
      double* rc = &b.R(0, j);
      {  // diagonal: counted once (r2 = 0)
        const double g = gc[j];
        const double m = g * var;
        trace_g += g;
        sum_m += m;
        sum_g += g;
        sum_g_gram += g * dj;
        rc[j] = m;
      }
      for (Eigen::Index i = j + 1; i < n; ++i) {  // off-diagonal: counted twice (symmetry)
        const double g = gc[i];
        const double r2 = rc[i];
        const double m = g * var * std::exp(-0.5 * gamma * r2);
        sum_m += 2 * m;
        sum_mr += 2 * m * r2;
        sum_g += 2 * g;
        sum_g_gram += g * (b.diag[i] + dj - r2);  // 2 * g * gram_ij
        rc[i] = m;
      }
    }
    partial[static_cast<size_t>(t)] = {sum_m, sum_mr, sum_g, sum_g_gram, trace_g};
  });
  double sum_m = 0, sum_mr = 0, sum_g = 0, sum_g_gram = 0, trace_g = 0;
  for (const auto& p : partial) {
    sum_m += p[0];
    sum_mr += p[1];
    sum_g += p[2];
    sum_g_gram += p[3];
    trace_g += p[4];
  }
  symm_lower(1.0, b.R, b.Xaug, 0.0, b.P1);
  dXs = -2.0 * gamma * (b.P1.col(q).asDiagonal() * Xs - b.P1.leftCols(q));
  if (k.has_linear) {
    symm_lower(1.0, b.K, Xs, 0.0, *b.P2);
    dXs += (2.0 * lin) * *b.P2;
  }
  dlog.setZero(kKernelParamCount);
  dlog[kRbfVariance] = sum_m;
  dlog[kRbfInverseWidth] = -0.5 * gamma * sum_mr;
  if (k.has_linear) dlog[kLinearVariance] = lin * sum_g_gram;
  if (k.has_bias) dlog[kBias] = bias * sum_g;
  dlog[kNoisePrecision] = -trace_g * noise;
  return value;
}

}  // namespace

double first_frame_prior(const Eigen::MatrixXd& X, const DynamicsPairs& pairs, Eigen::MatrixXd& dX) {
  double value = 0;
  for (Eigen::Index f : pairs.first_index) {
    value += 0.5 * X.row(f).squaredNorm() + 0.5 * static_cast<double>(X.cols()) * kLog2Pi;
    dX.row(f) += X.row(f);
  }
  return value;
}

DynamicsPairs make_dynamics_pairs(const std::vector<int>& sequence_lengths, Eigen::Index n) {
  DynamicsPairs p;
  Eigen::Index start = 0;
  for (int len : sequence_lengths) {
    if (len < 1) throw std::invalid_argument("gpdm: every sequence needs at least one frame");
    p.first_index.push_back(start);
    for (Eigen::Index t = 1; t < len; ++t) {
      p.in_index.push_back(start + t - 1);
      p.out_index.push_back(start + t);
    }
    start += len;
  }
  if (start != n) throw std::invalid_argument("gpdm: sequence lengths sum to " + std::to_string(start) +
                                              " but Y has " + std::to_string(n) + " rows");
  return p;
}

GpdmObjective::GpdmObjective(Eigen::MatrixXd Y, const std::vector<int>& sequence_lengths, Eigen::Index latent_dim,
                             const Kernel& map_kernel, const Kernel& dyn_kernel, GpdmObjectiveOptions options)
    : Y_(std::move(Y)), map_kernel_(map_kernel), dyn_kernel_(dyn_kernel), options_(options) {
  if (latent_dim < 1) throw std::invalid_argument("gpdm: latent dimension must be >= 1");
  if (Y_.rows() < 2 || Y_.cols() < 1) throw std::invalid_argument("gpdm: Y must be [N >= 2][D >= 1]");
  if (!(options_.dynamics_weight >= 0)) throw std::invalid_argument("gpdm: dynamics_weight must be >= 0");
  if (!(options_.scale_prior_width > 0)) throw std::invalid_argument("gpdm: scale_prior_width must be > 0");
  if (options_.profile_scales && !options_.learn_scales)
    throw std::invalid_argument("gpdm: profile_scales needs learn_scales");
  pairs_ = make_dynamics_pairs(sequence_lengths, Y_.rows());
  auto& L = layout_;
  L.n = Y_.rows();
  L.q = latent_dim;
  L.d = Y_.cols();
  L.map_offset = L.n * L.q;
  L.map_count = map_kernel_.active_count();
  L.dyn_offset = L.map_offset + L.map_count;
  L.dyn_count = options_.dynamics_weight > 0 ? dyn_kernel_.active_count() : 0;
  L.w_offset = L.dyn_offset + L.dyn_count;
  L.w_count = options_.learn_scales && !options_.profile_scales ? L.d : 0;
  L.size = L.w_offset + L.w_count;

  const Eigen::Index n = L.n, q = L.q, nd = static_cast<Eigen::Index>(pairs_.in_index.size());
  X_.resize(n, q);
  w_ = Eigen::VectorXd::Ones(L.d);
  Ky_.resize(n, n);
  Ry_.resize(n, n);
  Ay_.resize(n, L.d);
  Yw_.resize(n, L.d);
  Xaug_.resize(n, q + 1);
  Py_.resize(n, q + 1);
  dX_.resize(n, q);
  diag_.resize(std::max(n, nd));
  if (L.dyn_count > 0) {
    Kx_.resize(nd, nd);
    Rx_.resize(nd, nd);
    Xin_.resize(nd, q);
    Xout_.resize(nd, q);
    Ax_.resize(nd, q);
    Px_.resize(nd, q + 1);
    XinAug_.resize(nd, q + 1);
    dXin_.resize(nd, q);
    Gx_in_.resize(nd, q);
  }
  // Touch the big buffers once so page faults are paid here, not in the first evaluation.
  Ky_.setZero();
  Ry_.setZero();
  Kx_.setZero();
  Rx_.setZero();
}

std::size_t GpdmObjective::buffer_bytes() const {
  const auto sz = [](const Eigen::MatrixXd& m) { return static_cast<std::size_t>(m.size()) * sizeof(double); };
  return sz(Ky_) + sz(Ry_) + sz(Kx_) + sz(Rx_) + sz(Ay_) + sz(Xaug_) + sz(Py_) + sz(Xin_) + sz(Xout_) + sz(Ax_) +
         sz(Px_) + sz(Gx_in_) + sz(dX_) + sz(Y_);
}

Eigen::VectorXd GpdmObjective::pack(const Eigen::MatrixXd& X, const Kernel& map_kernel, const Kernel& dyn_kernel,
                                    const Eigen::VectorXd& w) const {
  const auto& L = layout_;
  if (X.rows() != L.n || X.cols() != L.q) throw std::invalid_argument("gpdm pack: X must be [N][Q]");
  if (w.size() != L.d) throw std::invalid_argument("gpdm pack: w must be [D]");
  Eigen::VectorXd theta(L.size);
  theta.head(L.n * L.q) = Eigen::Map<const Eigen::VectorXd>(X.data(), L.n * L.q);
  theta.segment(L.map_offset, L.map_count) = map_kernel.log_params();
  if (L.dyn_count) theta.segment(L.dyn_offset, L.dyn_count) = dyn_kernel.log_params();
  if (L.w_count) theta.segment(L.w_offset, L.w_count) = w.array().log().matrix();
  return theta;
}

void GpdmObjective::unpack(const Eigen::VectorXd& theta, Eigen::MatrixXd& X, Kernel& map_kernel, Kernel& dyn_kernel,
                           Eigen::VectorXd& w) const {
  const auto& L = layout_;
  if (theta.size() != L.size) throw std::invalid_argument("gpdm unpack: theta has the wrong size");
  X = Eigen::Map<const Eigen::MatrixXd>(theta.data(), L.n, L.q);
  map_kernel = map_kernel_;
  map_kernel.set_log_params(theta.segment(L.map_offset, L.map_count));
  dyn_kernel = dyn_kernel_;
  if (L.dyn_count) dyn_kernel.set_log_params(theta.segment(L.dyn_offset, L.dyn_count));
  w = L.w_count ? Eigen::VectorXd(theta.segment(L.w_offset, L.w_count).array().exp()) : Eigen::VectorXd::Ones(L.d);
}

double GpdmObjective::mapping_term(Eigen::VectorXd& grad) {
  const auto& L = layout_;
  const Eigen::Index q = L.q;
  Xaug_.leftCols(q) = X_;
  Xaug_.col(q).setOnes();
  DenseGpBuffers b{Ky_, Ry_, Ay_, Xaug_, Py_, nullptr, diag_};
  Eigen::MatrixXd P2;
  if (map_kernel_.has_linear) {
    P2.resize(L.n, q);
    b.P2 = &P2;
  }
  Eigen::VectorXd dlog;
  const double kappa2 = options_.scale_prior_width * options_.scale_prior_width;
  double value;
  if (options_.profile_scales) {
    value = dense_gp_term(map_kernel_, X_, Y_, 1.0, b, dX_, dlog, &w_, 1.0 / kappa2);
  } else {
    Yw_.noalias() = Y_ * w_.asDiagonal();
    value = dense_gp_term(map_kernel_, X_, Yw_, 1.0, b, dX_, dlog);
  }
  if (!std::isfinite(value)) return value;
  int count = 0;
  const auto idx = map_kernel_.active_params(count);
  for (int i = 0; i < count; ++i) {
    const auto p = static_cast<KernelParam>(idx[i]);
    grad[L.map_offset + i] = dlog[p] + (Kernel::has_scale_prior(p) ? 1.0 : 0.0);
    if (p == kRbfInverseWidth && options_.fix_mapping_width) grad[L.map_offset + i] = 0;
    if ((p == kRbfVariance || p == kNoisePrecision) && options_.fix_mapping_snr) grad[L.map_offset + i] = 0;
    if (Kernel::has_scale_prior(p)) terms_.priors += std::log(map_kernel_.value(p));
  }
  // -N log|W| + sum w^2 / (2 kappa^2); dF/dlog w_k = w_k y_k.A_k - N + w_k^2 / kappa^2
  value -= static_cast<double>(L.n) * w_.array().log().sum();
  terms_.priors += w_.squaredNorm() / (2 * kappa2);
  if (L.w_count) {
    for (Eigen::Index k = 0; k < L.d; ++k)
      grad[L.w_offset + k] = w_[k] * Y_.col(k).dot(Ay_.col(k)) - static_cast<double>(L.n) + w_[k] * w_[k] / kappa2;
  }
  return value;
}

double GpdmObjective::dynamics_term(Eigen::VectorXd& grad) {
  const auto& L = layout_;
  const Eigen::Index q = L.q, nd = Xin_.rows();
  const double lambda = options_.dynamics_weight;
  if (nd == 0) {
    // no pairs: only the hyperparameter priors remain
    int count = 0;
    const auto idx = dyn_kernel_.active_params(count);
    for (int i = 0; i < count; ++i) {
      const auto p = static_cast<KernelParam>(idx[i]);
      grad[L.dyn_offset + i] = Kernel::has_scale_prior(p) ? 1.0 : 0.0;
      if (Kernel::has_scale_prior(p)) terms_.priors += std::log(dyn_kernel_.value(p));
    }
    return 0;
  }
  for (Eigen::Index i = 0; i < nd; ++i) {
    Xin_.row(i) = X_.row(pairs_.in_index[static_cast<size_t>(i)]);
    Xout_.row(i) = X_.row(pairs_.out_index[static_cast<size_t>(i)]);
  }
  XinAug_.leftCols(q) = Xin_;
  XinAug_.col(q).setOnes();
  DenseGpBuffers b{Kx_, Rx_, Ax_, XinAug_, Px_, &Gx_in_, diag_};
  Eigen::VectorXd dlog;
  const double value = dense_gp_term(dyn_kernel_, Xin_, Xout_, lambda, b, dXin_, dlog);
  if (!std::isfinite(value)) return value;
  int count = 0;
  const auto idx = dyn_kernel_.active_params(count);
  for (int i = 0; i < count; ++i) {
    const auto p = static_cast<KernelParam>(idx[i]);
    grad[L.dyn_offset + i] = options_.fix_dynamics_kernel ? 0.0 : dlog[p] + (Kernel::has_scale_prior(p) ? 1.0 : 0.0);
    if (Kernel::has_scale_prior(p)) terms_.priors += std::log(dyn_kernel_.value(p));
  }
  for (Eigen::Index i = 0; i < nd; ++i) {
    dX_.row(pairs_.in_index[static_cast<size_t>(i)]) += dXin_.row(i);
    dX_.row(pairs_.out_index[static_cast<size_t>(i)]) += lambda * Ax_.row(i);
  }
  return value;
}

double GpdmObjective::evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd& grad) {
  const auto& L = layout_;
  unpack(theta, X_, map_kernel_, dyn_kernel_, w_);
  terms_ = GpdmTerms{};
  grad.setZero(L.size);
  const double mapping = mapping_term(grad);
  if (!std::isfinite(mapping)) return std::numeric_limits<double>::infinity();
  terms_.mapping = mapping;
  double dynamics = 0;
  if (L.dyn_count) {
    dynamics = dynamics_term(grad);
    if (!std::isfinite(dynamics)) return std::numeric_limits<double>::infinity();
  }
  terms_.dynamics = dynamics;
  // First frame of each sequence ~ N(0, I) (only with dynamics: the GPLVM has no latent prior here).
  if (L.dyn_count) terms_.first_frames += first_frame_prior(X_, pairs_, dX_);
  grad.head(L.n * L.q) = Eigen::Map<const Eigen::VectorXd>(dX_.data(), L.n * L.q);
  return terms_.mapping + terms_.dynamics + terms_.first_frames + terms_.priors;
}

}  // namespace coverbal::gp
