// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/sparse_gpdm_objective.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>

namespace coverbal::gp {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;
constexpr double kJitter = 1e-6;

double log_det(const Eigen::LLT<Eigen::MatrixXd>& llt) {
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}
}  // namespace

double dtc_gp_term(const Kernel& k, const Eigen::MatrixXd& Xs, const Eigen::MatrixXd& T, const Eigen::MatrixXd& Z,
                   double weight, Eigen::MatrixXd& dXs, Eigen::MatrixXd& dT, Eigen::MatrixXd& dZ, Eigen::VectorXd& dlog) {
  const Eigen::Index n = Xs.rows(), m = Z.rows(), c = T.cols();
  const double s2 = 1.0 / k.noise_precision;
  Eigen::MatrixXd Kmm = cross_kernel(k, Z, Z);
  Kmm.diagonal().array() += kJitter;
  const Eigen::MatrixXd Knm = cross_kernel(k, Xs, Z);
  Eigen::MatrixXd A = s2 * Kmm;
  A.selfadjointView<Eigen::Lower>().rankUpdate(Knm.transpose());
  A.triangularView<Eigen::StrictlyUpper>() = A.transpose().triangularView<Eigen::StrictlyUpper>();
  const Eigen::LLT<Eigen::MatrixXd> llt_mm(Kmm), llt_a(A);
  if (llt_mm.info() != Eigen::Success || llt_a.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd P = Knm.transpose() * T;  // [m][c]
  const Eigen::MatrixXd C = llt_a.solve(P);       // [m][c]
  const double tt = T.squaredNorm(), pc = P.cwiseProduct(C).sum();
  const double cd = static_cast<double>(c);
  const double value = cd / 2 * (log_det(llt_a) - log_det(llt_mm) + static_cast<double>(n - m) * std::log(s2)) +
                       (tt - pc) / (2 * s2) + 0.5 * static_cast<double>(n) * cd * kLog2Pi;

  const Eigen::MatrixXd Ainv = llt_a.solve(Eigen::MatrixXd::Identity(m, m));
  const Eigen::MatrixXd Kmm_inv = llt_mm.solve(Eigen::MatrixXd::Identity(m, m));
  const Eigen::MatrixXd GA = cd / 2 * Ainv + C * C.transpose() / (2 * s2);  // dF/dA
  const Eigen::MatrixXd GKmm = weight * (-cd / 2 * Kmm_inv + s2 * GA);
  const Eigen::MatrixXd GKnm = weight * (2.0 * Knm * GA - T * C.transpose() / s2);
  dT = weight * (T - Knm * C) / s2;
  dXs = Eigen::MatrixXd::Zero(n, Xs.cols());
  dlog = Eigen::VectorXd::Zero(kKernelParamCount);
  Eigen::MatrixXd dZ2 = Eigen::MatrixXd::Zero(m, Z.cols());
  accumulate_cross_gradient(k, Z, Z, GKmm, &dZ, &dZ2, &dlog);
  dZ += dZ2;
  accumulate_cross_gradient(k, Xs, Z, GKnm, &dXs, &dZ, &dlog);
  const double dF_ds2 = cd / 2 * static_cast<double>(n - m) / s2 + GA.cwiseProduct(Kmm).sum() - (tt - pc) / (2 * s2 * s2);
  dlog[kNoisePrecision] += weight * dF_ds2 * (-s2);  // s2 = 1/p: ds2/dlog p = -s2
  return weight * value;
}

SparseGpdmObjective::SparseGpdmObjective(Eigen::MatrixXd Y, const std::vector<int>& sequence_lengths,
                                         Eigen::Index latent_dim, Eigen::Index inducing_points, const Kernel& map_kernel,
                                         const Kernel& dyn_kernel, GpdmObjectiveOptions options)
    : Y_(std::move(Y)), map_kernel_(map_kernel), dyn_kernel_(dyn_kernel), options_(options) {
  if (latent_dim < 1) throw std::invalid_argument("sparse gpdm: latent dimension must be >= 1");
  if (inducing_points < 1 || inducing_points > Y_.rows())
    throw std::invalid_argument("sparse gpdm: need 1 <= inducing points <= N");
  if (!(options_.dynamics_weight >= 0)) throw std::invalid_argument("sparse gpdm: dynamics_weight must be >= 0");
  pairs_ = make_dynamics_pairs(sequence_lengths, Y_.rows());
  auto& L = layout_;
  L.n = Y_.rows();
  L.q = latent_dim;
  L.d = Y_.cols();
  L.m = inducing_points;
  const bool dyn = options_.dynamics_weight > 0 && !pairs_.in_index.empty();
  L.zmap_offset = L.n * L.q;
  L.zdyn_offset = L.zmap_offset + L.m * L.q;
  L.zdyn_count = dyn ? L.m * L.q : 0;
  L.map_offset = L.zdyn_offset + L.zdyn_count;
  L.map_count = map_kernel_.active_count();
  L.dyn_offset = L.map_offset + L.map_count;
  L.dyn_count = dyn ? dyn_kernel_.active_count() : 0;
  L.w_offset = L.dyn_offset + L.dyn_count;
  L.w_count = options_.learn_scales ? L.d : 0;
  L.size = L.w_offset + L.w_count;
}

Eigen::VectorXd SparseGpdmObjective::pack(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Zmap,
                                          const Eigen::MatrixXd& Zdyn, const Kernel& map_kernel,
                                          const Kernel& dyn_kernel, const Eigen::VectorXd& w) const {
  const auto& L = layout_;
  if (X.rows() != L.n || X.cols() != L.q) throw std::invalid_argument("sparse gpdm pack: X must be [N][Q]");
  if (Zmap.rows() != L.m || Zmap.cols() != L.q) throw std::invalid_argument("sparse gpdm pack: Zmap must be [M][Q]");
  if (L.zdyn_count && (Zdyn.rows() != L.m || Zdyn.cols() != L.q))
    throw std::invalid_argument("sparse gpdm pack: Zdyn must be [M][Q]");
  if (w.size() != L.d) throw std::invalid_argument("sparse gpdm pack: w must be [D]");
  Eigen::VectorXd theta(L.size);
  theta.head(L.n * L.q) = Eigen::Map<const Eigen::VectorXd>(X.data(), L.n * L.q);
  theta.segment(L.zmap_offset, L.m * L.q) = Eigen::Map<const Eigen::VectorXd>(Zmap.data(), L.m * L.q);
  if (L.zdyn_count) theta.segment(L.zdyn_offset, L.zdyn_count) = Eigen::Map<const Eigen::VectorXd>(Zdyn.data(), L.m * L.q);
  theta.segment(L.map_offset, L.map_count) = map_kernel.log_params();
  if (L.dyn_count) theta.segment(L.dyn_offset, L.dyn_count) = dyn_kernel.log_params();
  if (L.w_count) theta.segment(L.w_offset, L.w_count) = w.array().log().matrix();
  return theta;
}

void SparseGpdmObjective::unpack(const Eigen::VectorXd& theta, Eigen::MatrixXd& X, Eigen::MatrixXd& Zmap,
                                 Eigen::MatrixXd& Zdyn, Kernel& map_kernel, Kernel& dyn_kernel,
                                 Eigen::VectorXd& w) const {
  const auto& L = layout_;
  if (theta.size() != L.size) throw std::invalid_argument("sparse gpdm unpack: theta has the wrong size");
  X = Eigen::Map<const Eigen::MatrixXd>(theta.data(), L.n, L.q);
  Zmap = Eigen::Map<const Eigen::MatrixXd>(theta.data() + L.zmap_offset, L.m, L.q);
  if (L.zdyn_count) Zdyn = Eigen::Map<const Eigen::MatrixXd>(theta.data() + L.zdyn_offset, L.m, L.q);
  else Zdyn.resize(0, L.q);
  map_kernel = map_kernel_;
  map_kernel.set_log_params(theta.segment(L.map_offset, L.map_count));
  dyn_kernel = dyn_kernel_;
  if (L.dyn_count) dyn_kernel.set_log_params(theta.segment(L.dyn_offset, L.dyn_count));
  w = L.w_count ? Eigen::VectorXd(theta.segment(L.w_offset, L.w_count).array().exp()) : Eigen::VectorXd::Ones(L.d);
}

double SparseGpdmObjective::evaluate(const Eigen::VectorXd& theta, Eigen::VectorXd& grad) {
  const auto& L = layout_;
  Eigen::MatrixXd X, Zmap, Zdyn;
  Kernel map, dyn;
  Eigen::VectorXd w;
  unpack(theta, X, Zmap, Zdyn, map, dyn, w);
  terms_ = GpdmTerms{};
  grad.setZero(L.size);
  Eigen::MatrixXd dX(L.n, L.q), dT, dZmap = Eigen::MatrixXd::Zero(L.m, L.q);
  Eigen::VectorXd dlog;

  // mapping: T = Y W
  const Eigen::MatrixXd T = Y_ * w.asDiagonal();
  double mapping = dtc_gp_term(map, X, T, Zmap, 1.0, dX, dT, dZmap, dlog);
  if (!std::isfinite(mapping)) return std::numeric_limits<double>::infinity();
  const double kappa2 = options_.scale_prior_width * options_.scale_prior_width;
  mapping -= static_cast<double>(L.n) * w.array().log().sum();
  terms_.priors += w.squaredNorm() / (2 * kappa2);
  if (L.w_count)
    for (Eigen::Index k = 0; k < L.d; ++k)  // dF/dlog w_k = w_k * (dF/dT_k . y_k) - N + w_k^2 / kappa^2
      grad[L.w_offset + k] = w[k] * dT.col(k).dot(Y_.col(k)) - static_cast<double>(L.n) + w[k] * w[k] / kappa2;
  auto put_kernel = [&](const Kernel& kern, Eigen::Index offset, const Eigen::VectorXd& dl) {
    int count = 0;
    const auto idx = kern.active_params(count);
    for (int i = 0; i < count; ++i) {
      const auto p = static_cast<KernelParam>(idx[i]);
      grad[offset + i] = dl[p] + (Kernel::has_scale_prior(p) ? 1.0 : 0.0);
      if (Kernel::has_scale_prior(p)) terms_.priors += std::log(kern.value(p));
    }
  };
  put_kernel(map, L.map_offset, dlog);
  terms_.mapping = mapping;
  grad.segment(L.zmap_offset, L.m * L.q) = Eigen::Map<const Eigen::VectorXd>(dZmap.data(), L.m * L.q);

  if (L.dyn_count) {
    const Eigen::Index nd = static_cast<Eigen::Index>(pairs_.in_index.size());
    Eigen::MatrixXd Xin(nd, L.q), Xout(nd, L.q), dXin, dXout, dZdyn = Eigen::MatrixXd::Zero(L.m, L.q);
    for (Eigen::Index i = 0; i < nd; ++i) {
      Xin.row(i) = X.row(pairs_.in_index[static_cast<size_t>(i)]);
      Xout.row(i) = X.row(pairs_.out_index[static_cast<size_t>(i)]);
    }
    const double dynamics = dtc_gp_term(dyn, Xin, Xout, Zdyn, options_.dynamics_weight, dXin, dXout, dZdyn, dlog);
    if (!std::isfinite(dynamics)) return std::numeric_limits<double>::infinity();
    terms_.dynamics = dynamics;
    for (Eigen::Index i = 0; i < nd; ++i) {
      dX.row(pairs_.in_index[static_cast<size_t>(i)]) += dXin.row(i);
      dX.row(pairs_.out_index[static_cast<size_t>(i)]) += dXout.row(i);
    }
    put_kernel(dyn, L.dyn_offset, dlog);
    grad.segment(L.zdyn_offset, L.zdyn_count) = Eigen::Map<const Eigen::VectorXd>(dZdyn.data(), L.m * L.q);
    terms_.first_frames += first_frame_prior(X, pairs_, dX);
  }
  grad.head(L.n * L.q) = Eigen::Map<const Eigen::VectorXd>(dX.data(), L.n * L.q);
  return terms_.mapping + terms_.dynamics + terms_.first_frames + terms_.priors;
}

}  // namespace coverbal::gp
