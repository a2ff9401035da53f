// SPDX-License-Identifier: GPL-3.0-or-later
// The trained model: prediction (mean, variance), projection of poses to latent points, path statistics.
#include "learn/gp/gpdm.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <thread>

#include <Eigen/Cholesky>

#include "learn/gp/gpdm_objective.h"
#include "learn/gp/linalg.h"
#include "learn/optim/lbfgs.h"

namespace coverbal::gp {

StepStatistics step_statistics(const Eigen::MatrixXd& X, const std::vector<int>& lengths) {
  std::vector<double> steps;
  double accel = 0;
  long accel_count = 0;
  Eigen::Index start = 0;
  for (int len : lengths) {
    for (Eigen::Index t = start + 1; t < start + len; ++t) {
      steps.push_back((X.row(t) - X.row(t - 1)).norm());
      if (t + 1 < start + len) {
        accel += (X.row(t + 1) - 2 * X.row(t) + X.row(t - 1)).norm();
        ++accel_count;
      }
    }
    start += len;
  }
  StepStatistics s;
  if (steps.empty()) return s;
  std::sort(steps.begin(), steps.end());
  double sum = 0;
  for (double v : steps) sum += v;
  s.mean = sum / static_cast<double>(steps.size());
  s.median = steps[steps.size() / 2];
  s.p95 = steps[std::min(steps.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(steps.size())))];
  s.max = steps.back();
  if (accel_count > 0 && s.mean > 0) s.mean_acceleration_ratio = accel / static_cast<double>(accel_count) / s.mean;
  return s;
}

void GpdmModel::prepare_dense_support(const Eigen::MatrixXd& Ya, double profile_prior, bool with_variance) {
  GpdmModel& m = *this;
  Eigen::MatrixXd K = train_kernel(m.mapping, m.X);
  if (!cholesky_lower(K)) throw std::runtime_error("gpdm: K_Y is not positive definite");
  Eigen::MatrixXd B = Ya;
  if (profile_prior >= 0) {
    cholesky_solve(K, B);  // K^-1 Y
    for (Eigen::Index j = 0; j < Ya.cols(); ++j) {
      const double w = profiled_scale(Ya.rows(), Ya.col(j).dot(B.col(j)), profile_prior);
      m.scales[m.active_dims[static_cast<size_t>(j)]] = w;
      B.col(j) *= w;
    }
  } else {
    for (Eigen::Index j = 0; j < Ya.cols(); ++j) B.col(j) *= m.scales[m.active_dims[static_cast<size_t>(j)]];
    cholesky_solve(K, B);
  }
  m.support = m.X;
  m.alpha = std::move(B);
  m.inducing.resize(0, m.X.cols());
  if (with_variance) {
    if (!inverse_from_cholesky(K)) throw std::runtime_error("gpdm: K_Y inverse failed");
    symmetrize_from_lower(K);
    m.variance_matrix = std::move(K);
  } else {
    m.variance_matrix.resize(0, 0);
  }
  m.fitted = m.predict_mean(m.X);
}

void GpdmModel::prepare_dense(const Eigen::MatrixXd& Y) { prepare_dense_support(active_columns(Y), -1.0, true); }

Eigen::MatrixXd GpdmModel::active_columns(const Eigen::MatrixXd& Y) const {
  Eigen::MatrixXd out(Y.rows(), static_cast<Eigen::Index>(active_dims.size()));
  for (size_t j = 0; j < active_dims.size(); ++j)
    out.col(static_cast<Eigen::Index>(j)) = Y.col(active_dims[j]).array() - mean[active_dims[j]];
  return out;
}

void GpdmModel::set_active_scales(const Eigen::VectorXd& w) {
  if (w.size() != static_cast<Eigen::Index>(active_dims.size()))
    throw std::invalid_argument("gpdm: W must have one entry per active dimension");
  scales.setOnes(pose_dim());
  for (size_t j = 0; j < active_dims.size(); ++j) scales[active_dims[j]] = w[static_cast<Eigen::Index>(j)];
}

void GpdmModel::prepare_sparse(const Eigen::MatrixXd& Y) {
  const Eigen::MatrixXd Ya = active_columns(Y);
  Eigen::VectorXd w(Ya.cols());
  for (Eigen::Index j = 0; j < Ya.cols(); ++j) w[j] = scales[active_dims[static_cast<size_t>(j)]];
  const double s2 = 1.0 / mapping.noise_precision;
  Eigen::MatrixXd Kmm = cross_kernel(mapping, inducing, inducing);
  Kmm.diagonal().array() += 1e-6;
  const Eigen::MatrixXd Knm = cross_kernel(mapping, X, inducing);
  const Eigen::MatrixXd A = s2 * Kmm + Knm.transpose() * Knm;
  const Eigen::LLT<Eigen::MatrixXd> llt_a(A), llt_mm(Kmm);
  if (llt_a.info() != Eigen::Success || llt_mm.info() != Eigen::Success)
    throw std::runtime_error("gpdm: sparse model matrices are not positive definite");
  const Eigen::Index m = inducing.rows();
  support = inducing;
  alpha = llt_a.solve(Knm.transpose() * (Ya * w.asDiagonal()));
  variance_matrix = llt_mm.solve(Eigen::MatrixXd::Identity(m, m)) - s2 * llt_a.solve(Eigen::MatrixXd::Identity(m, m));
  fitted = predict_mean(X);
}

Eigen::MatrixXd GpdmModel::predict_mean(const Eigen::MatrixXd& Xs) const {
  if (Xs.cols() != support.cols()) throw std::invalid_argument("gpdm predict: latent points must be [M][Q]");
  const Eigen::MatrixXd scaled = cross_kernel(mapping, Xs, support) * alpha;  // [M][D']
  Eigen::MatrixXd out = mean.transpose().replicate(Xs.rows(), 1);
  for (size_t j = 0; j < active_dims.size(); ++j) {
    const int d = active_dims[j];
    out.col(d) += scaled.col(static_cast<Eigen::Index>(j)) / scales[d];
  }
  return out;
}

Eigen::MatrixXd GpdmModel::predict_variance(const Eigen::MatrixXd& Xs) const {
  if (Xs.cols() != support.cols()) throw std::invalid_argument("gpdm predict: latent points must be [M][Q]");
  const Eigen::MatrixXd Ks = cross_kernel(mapping, Xs, support);  // [M][S]
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(Xs.rows(), pose_dim());
  const Eigen::VectorXd quad = (Ks * variance_matrix).cwiseProduct(Ks).rowwise().sum();
  for (Eigen::Index i = 0; i < Xs.rows(); ++i) {
    const double s2 = std::max(0.0, mapping.diagonal(Xs.row(i).transpose()) - quad[i]) + 1.0 / mapping.noise_precision;
    for (int d : active_dims) out(i, d) = s2 / (scales[d] * scales[d]);
  }
  return out;
}

ProjectionObjective::ProjectionObjective(const GpdmModel& model, const Eigen::VectorXd& y, bool use_variance)
    : m_(model), use_variance_(use_variance) {
  if (y.size() != model.pose_dim()) throw std::invalid_argument("gpdm project: pose has the wrong dimension");
  yhat_.resize(static_cast<Eigen::Index>(model.active_dims.size()));
  for (size_t j = 0; j < model.active_dims.size(); ++j) {
    const int d = model.active_dims[j];
    yhat_[static_cast<Eigen::Index>(j)] = model.scales[d] * (y[d] - model.mean[d]);
  }
}

//   dk_i/dx = -gamma (x - s_i) k_rbf_i + linear s_i;  ds2/dx = dk(x,x)/dx - 2 dK^T V k;  dr/dx = -alpha^T dK
double ProjectionObjective::evaluate(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
  const Kernel& k = m_.mapping;
  const Eigen::MatrixXd& S = m_.support;
  const Eigen::VectorXd r2 = (S.rowwise() - x.transpose()).rowwise().squaredNorm();
  const Eigen::VectorXd krbf = (r2 * (-0.5 * k.rbf_inverse_width)).array().exp() * k.rbf_variance;
  Eigen::VectorXd kx = krbf;
  if (k.has_linear) kx += k.linear_variance * S * x;
  if (k.has_bias) kx.array() += k.bias;
  Eigen::MatrixXd dK = (-k.rbf_inverse_width) * (krbf.asDiagonal() * (x.transpose().replicate(S.rows(), 1) - S));
  if (k.has_linear) dK += k.linear_variance * S;
  if (!use_variance_) {
    const Eigen::VectorXd r = yhat_ - m_.alpha.transpose() * kx;
    grad = -(dK.transpose() * (m_.alpha * r));
    return 0.5 * r.squaredNorm();
  }
  const Eigen::VectorXd Vk = m_.variance_matrix * kx;
  const double s2 = k.diagonal(x) + 1.0 / k.noise_precision - kx.dot(Vk);
  if (!(s2 > 0)) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd r = yhat_ - m_.alpha.transpose() * kx;  // [D']
  const double dd = static_cast<double>(r.size());
  const double f = r.squaredNorm() / (2 * s2) + 0.5 * dd * std::log(s2);
  Eigen::VectorXd ds2 = -2.0 * dK.transpose() * Vk;
  if (k.has_linear) ds2 += 2.0 * k.linear_variance * x;
  grad = -(dK.transpose() * (m_.alpha * r)) / s2 + (dd / (2 * s2) - r.squaredNorm() / (2 * s2 * s2)) * ds2;
  return f;
}

Eigen::VectorXd GpdmModel::project(const Eigen::VectorXd& y, int max_iterations, bool use_variance) const {
  ProjectionObjective objective(*this, y, use_variance);
  // nearest training reconstruction in W-scaled distance
  Eigen::Index best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < fitted.rows(); ++i) {
    double s = 0;
    for (int d : active_dims) s += std::pow(scales[d] * (fitted(i, d) - y[d]), 2);
    if (s < best_d) {
      best_d = s;
      best = i;
    }
  }
  optim::LbfgsParams p;
  p.max_iterations = max_iterations;
  p.max_evaluations = 5 * max_iterations + 10;
  p.gradient_tolerance = 1e-6;
  const Eigen::VectorXd x0 = X.row(best).transpose();
  if (max_iterations == 0) return x0;
  return optim::minimize_lbfgs(objective, x0, p).x;
}

Eigen::MatrixXd GpdmModel::project_all(const Eigen::MatrixXd& Ys, int max_iterations, bool use_variance,
                                       int threads) const {
  Eigen::MatrixXd out(Ys.rows(), latent_dim());
  const Eigen::Index n = Ys.rows();
  const int t = static_cast<int>(std::clamp<Eigen::Index>(threads, 1, std::max<Eigen::Index>(1, n)));
  std::vector<std::exception_ptr> errors(static_cast<size_t>(t));
  auto run = [&](int part) {  // interleaved rows: neighbouring poses cost about the same
    try {
      for (Eigen::Index i = part; i < n; i += t)
        out.row(i) = project(Ys.row(i).transpose(), max_iterations, use_variance).transpose();
    } catch (...) {
      errors[static_cast<size_t>(part)] = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int part = 1; part < t; ++part) pool.emplace_back(run, part);
  run(0);
  for (std::thread& th : pool) th.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
  return out;
}

double GpdmModel::reconstruction_rms(const Eigen::MatrixXd& Ys, int max_iterations, int threads) const {
  if (Ys.rows() == 0) return 0;
  const Eigen::MatrixXd rec = predict_mean(project_all(Ys, max_iterations, false, threads));
  return std::sqrt((rec - Ys).squaredNorm() / static_cast<double>(Ys.size()));
}

}  // namespace coverbal::gp
