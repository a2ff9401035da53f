// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/latent_predictor.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "learn/gp/linalg.h"

namespace coverbal::gp {

namespace {
constexpr double kLog2Pi = 1.8378770664093453;
}

GpRegressionObjective::GpRegressionObjective(Eigen::MatrixXd inputs, Eigen::MatrixXd targets, const Kernel& structure)
    : U_(std::move(inputs)), T_(std::move(targets)), kernel_(structure) {
  if (U_.rows() != T_.rows() || U_.rows() < 1) throw std::invalid_argument("gp regression: inputs/targets rows differ");
  K_.resize(U_.rows(), U_.rows());
}

double GpRegressionObjective::evaluate(const Eigen::VectorXd& log_theta, Eigen::VectorXd& grad) {
  if (!log_theta.allFinite() || log_theta.cwiseAbs().maxCoeff() > 30) return std::numeric_limits<double>::infinity();
  kernel_.set_log_params(log_theta);
  const Eigen::Index n = U_.rows(), c = T_.cols();
  K_ = train_kernel(kernel_, U_);
  if (!cholesky_lower(K_)) return std::numeric_limits<double>::infinity();
  const double log_det = log_det_from_cholesky(K_);
  A_ = T_;
  cholesky_solve(K_, A_);
  const double value = 0.5 * static_cast<double>(c) * log_det + 0.5 * T_.cwiseProduct(A_).sum() +
                       0.5 * static_cast<double>(n * c) * kLog2Pi;
  if (!inverse_from_cholesky(K_)) return std::numeric_limits<double>::infinity();
  syrk_lower(-0.5, A_, 0.5 * static_cast<double>(c), K_);  // G = 1/2 (c K^{-1} - A A^T)
  symmetrize_from_lower(K_);
  Eigen::VectorXd dlog = Eigen::VectorXd::Zero(kKernelParamCount);
  accumulate_train_gradient(kernel_, U_, K_, nullptr, &dlog);
  int count = 0;
  const auto idx = kernel_.active_params(count);
  grad.resize(count);
  for (int i = 0; i < count; ++i) grad[i] = dlog[idx[i]];
  return value;
}

void SecondOrderPredictor::training_triples(const Eigen::MatrixXd& X, const std::vector<int>& lengths,
                                            PredictorDirection direction, Eigen::MatrixXd& A, Eigen::MatrixXd& B,
                                            Eigen::MatrixXd& T) {
  Eigen::Index count = 0, total = 0;
  for (int len : lengths) {
    if (len < 1) throw std::invalid_argument("latent predictor: sequence lengths must be >= 1");
    count += std::max(0, len - 2);
    total += len;
  }
  if (total != X.rows()) throw std::invalid_argument("latent predictor: sequence lengths do not sum to N");
  const Eigen::Index q = X.cols();
  A.resize(count, q);
  B.resize(count, q);
  T.resize(count, q);
  Eigen::Index row = 0, start = 0;
  for (int len : lengths) {
    for (Eigen::Index t = 2; t < len; ++t, ++row) {
      if (direction == PredictorDirection::kForward) {
        A.row(row) = X.row(start + t - 2);
        B.row(row) = X.row(start + t - 1);
        T.row(row) = X.row(start + t);
      } else {  // x_s = g(x_{s+2}, x_{s+1}) with s = start + len - 1 - t
        const Eigen::Index s = start + len - 1 - t;
        A.row(row) = X.row(s + 2);
        B.row(row) = X.row(s + 1);
        T.row(row) = X.row(s);
      }
    }
    start += len;
  }
}

SecondOrderPredictor SecondOrderPredictor::train(const Eigen::MatrixXd& X, const std::vector<int>& lengths,
                                                 PredictorDirection direction, const PredictorConfig& config,
                                                 const Progress& progress) {
  Eigen::MatrixXd A, B, T;
  training_triples(X, lengths, direction, A, B, T);
  if (A.rows() < 1) throw std::invalid_argument("latent predictor: need a training sequence of at least 3 frames");
  const Eigen::Index q = X.cols();
  // evenly spaced subset when there are too many pairs
  Eigen::Index p = A.rows();
  std::vector<Eigen::Index> rows;
  if (config.max_training_pairs > 0 && p > config.max_training_pairs) {
    for (int i = 0; i < config.max_training_pairs; ++i)
      rows.push_back(static_cast<Eigen::Index>(static_cast<double>(i) * static_cast<double>(p) / config.max_training_pairs));
    p = static_cast<Eigen::Index>(rows.size());
  } else {
    for (Eigen::Index i = 0; i < p; ++i) rows.push_back(i);
  }
  SecondOrderPredictor model;
  model.direction = direction;
  model.inputs.resize(p, 2 * q);
  Eigen::MatrixXd steps(p, q);
  for (Eigen::Index i = 0; i < p; ++i) {
    const Eigen::Index r = rows[static_cast<size_t>(i)];
    model.inputs.row(i) << A.row(r), B.row(r);
    steps.row(i) = T.row(r) - B.row(r);
  }
  // Initial hyperparameters from the data scale: width ~ median input spread, noise ~ 1% of step variance.
  Kernel k;
  k.has_linear = true;
  const double input_var = std::max(1e-12, (model.inputs.rowwise() - model.inputs.colwise().mean()).squaredNorm() /
                                               static_cast<double>(p));
  const double step_var = std::max(1e-12, steps.squaredNorm() / static_cast<double>(p * q));
  k.rbf_variance = step_var;
  k.rbf_inverse_width = 1.0 / input_var;
  k.linear_variance = step_var / input_var;
  k.noise_precision = 100.0 / step_var;
  GpRegressionObjective objective(model.inputs, steps, k);
  optim::LbfgsParams lp;
  lp.max_iterations = config.max_iterations;
  lp.max_evaluations = 5 * config.max_iterations + 10;
  lp.gradient_tolerance = 1e-5;
  lp.relative_decrease = 1e-9;
  const optim::LbfgsResult r = optim::minimize_lbfgs(objective, k.log_params(), lp, {}, progress);
  if (r.cancelled) throw Cancelled();
  k.set_log_params(r.x);
  model.kernel = k;
  Eigen::MatrixXd K = train_kernel(k, model.inputs);
  if (!cholesky_lower(K)) throw std::runtime_error("latent predictor: kernel matrix not positive definite");
  model.weights = steps;
  cholesky_solve(K, model.weights);
  model.prepare();
  return model;
}

void SecondOrderPredictor::prepare() {
  if (inputs.rows() != weights.rows() || inputs.cols() != 2 * weights.cols())
    throw std::invalid_argument("latent predictor: inputs and weights differ in shape");
  input_norms_ = inputs.rowwise().squaredNorm();
  inputs_weights_ = inputs.transpose() * weights;
  weight_sums_ = weights.colwise().sum();
}

Eigen::VectorXd SecondOrderPredictor::predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const {
  const Eigen::Index q = latent_dim();
  if (a.size() != q || b.size() != q) throw std::invalid_argument("latent predictor: a and b must be [Q]");
  if (input_norms_.size() != inputs.rows() || inputs_weights_.rows() != inputs.cols() ||
      inputs_weights_.cols() != q)
    throw std::logic_error("latent predictor: predict() before prepare()");
  thread_local Eigen::VectorXd k;  // [P] the RBF part of k(u, U), reused across calls on a thread
  k.resize(inputs.rows());
  k.noalias() = inputs.leftCols(q) * a;
  k.noalias() += inputs.rightCols(q) * b;
  const double uu = a.squaredNorm() + b.squaredNorm();
  k = ((uu + input_norms_.array() - 2.0 * k.array()).max(0.0) * (-0.5 * kernel.rbf_inverse_width)).exp() *
      kernel.rbf_variance;
  Eigen::VectorXd x = b;
  x.noalias() += weights.transpose() * k;
  if (kernel.has_linear) {
    x.noalias() += kernel.linear_variance * inputs_weights_.topRows(q).transpose() * a;
    x.noalias() += kernel.linear_variance * inputs_weights_.bottomRows(q).transpose() * b;
  }
  if (kernel.has_bias) x += kernel.bias * weight_sums_.transpose();
  return x;
}

std::map<std::string, Eigen::MatrixXd> SecondOrderPredictor::arrays(const std::string& prefix) const {
  std::map<std::string, Eigen::MatrixXd> a;
  Eigen::MatrixXd k(1, 8);
  k << kernel.rbf_variance, kernel.rbf_inverse_width, kernel.linear_variance, kernel.bias, kernel.noise_precision,
      kernel.has_linear ? 1 : 0, kernel.has_bias ? 1 : 0, direction == PredictorDirection::kForward ? 0 : 1;
  a[prefix + "kernel"] = k;
  a[prefix + "inputs"] = inputs;
  a[prefix + "weights"] = weights;
  return a;
}

SecondOrderPredictor SecondOrderPredictor::from_arrays(const std::map<std::string, Eigen::MatrixXd>& a,
                                                       const std::string& prefix) {
  auto get = [&](const std::string& name) -> const Eigen::MatrixXd& {
    auto it = a.find(prefix + name);
    if (it == a.end()) throw std::invalid_argument("latent predictor from_arrays: missing array " + prefix + name);
    return it->second;
  };
  const Eigen::MatrixXd& k = get("kernel");
  if (k.size() != 8) throw std::invalid_argument("latent predictor from_arrays: kernel must have 8 entries");
  SecondOrderPredictor m;
  m.kernel.rbf_variance = k(0);
  m.kernel.rbf_inverse_width = k(1);
  m.kernel.linear_variance = k(2);
  m.kernel.bias = k(3);
  m.kernel.noise_precision = k(4);
  m.kernel.has_linear = k(5) != 0;
  m.kernel.has_bias = k(6) != 0;
  m.direction = k(7) == 0 ? PredictorDirection::kForward : PredictorDirection::kBackward;
  m.inputs = get("inputs");
  m.weights = get("weights");
  if (m.inputs.rows() != m.weights.rows() || m.inputs.cols() != 2 * m.weights.cols())
    throw std::invalid_argument("latent predictor from_arrays: inconsistent shapes");
  m.prepare();
  return m;
}

}  // namespace coverbal::gp
