// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/gpdm.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "common/subsample.h"
#include "learn/gp/gpdm_objective.h"
#include "learn/gp/linalg.h"
#include "learn/gp/sparse_gpdm_objective.h"

namespace coverbal::gp {

void GpdmConfig::check() const {
  if (latent_dim < 1) throw std::invalid_argument("gpdm: latent_dim must be >= 1");
  if (!(dynamics_weight >= 0)) throw std::invalid_argument("gpdm: dynamics_weight must be >= 0");
  if (inducing_points < 0) throw std::invalid_argument("gpdm: inducing_points must be >= 0");
  if (max_iterations < 0 || max_evaluations < 1) throw std::invalid_argument("gpdm: bad iteration limits");
  if (blas_threads < 0) throw std::invalid_argument("gpdm: blas_threads must be >= 0");
  if (!(min_dimension_sd >= 0)) throw std::invalid_argument("gpdm: min_dimension_sd must be >= 0");
  if (relative_decrease_window < 1 || lbfgs_history < 1 || warm_start_stride < 0 || warm_start_iterations < 0)
    throw std::invalid_argument("gpdm: bad relative_decrease_window, lbfgs_history or warm_start_stride");
  if (!(mapping_snr >= 0)) throw std::invalid_argument("gpdm: mapping_snr must be >= 0");
  if (profile_scales && !learn_scales) throw std::invalid_argument("gpdm: profile_scales needs learn_scales");
  if (validation_interval < 1 || validation_patience < 1 || validation_projection_iterations < 0 ||
      !(validation_min_improvement >= 0 && validation_min_improvement < 1))
    throw std::invalid_argument("gpdm: bad validation_interval, validation_patience, validation_min_improvement or "
                                "validation_projection_iterations");
}

Eigen::MatrixXd pca_latent(const Eigen::MatrixXd& Yc, Eigen::Index q) {
  if (q > Yc.cols()) throw std::invalid_argument("gpdm: latent_dim must not exceed the pose dimension");
  const Eigen::MatrixXd cov = (Yc.transpose() * Yc) / std::max<double>(1.0, static_cast<double>(Yc.rows() - 1));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  // eigenvalues ascending: take the last q columns, largest first
  Eigen::MatrixXd V(Yc.cols(), q);
  for (Eigen::Index j = 0; j < q; ++j) V.col(j) = eig.eigenvectors().col(Yc.cols() - 1 - j);
  Eigen::MatrixXd X = Yc * V;
  const double top = std::sqrt(std::max(1e-300, eig.eigenvalues()[Yc.cols() - 1]));
  // Deterministic sign: the largest-magnitude loading of each component positive.
  for (Eigen::Index j = 0; j < q; ++j) {
    Eigen::Index imax;
    V.col(j).cwiseAbs().maxCoeff(&imax);
    if (V(imax, j) < 0) X.col(j) = -X.col(j);
  }
  return X / top;
}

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

namespace {

using Clock = std::chrono::steady_clock;

// Y [N][D] -> centred scaled-free active columns [N][D'].
Eigen::MatrixXd active_columns(const Eigen::MatrixXd& Y, const std::vector<int>& dims) {
  Eigen::MatrixXd out(Y.rows(), static_cast<Eigen::Index>(dims.size()));
  for (size_t j = 0; j < dims.size(); ++j) out.col(static_cast<Eigen::Index>(j)) = Y.col(dims[j]);
  return out;
}

// k-means++-free deterministic choice of inducing points: evenly spaced frames.
Eigen::MatrixXd evenly_spaced_rows(const Eigen::MatrixXd& X, Eigen::Index m) {
  return X(evenly_spaced_indices(X.rows(), m), Eigen::all);
}

// Frames kept by the warm start: every `stride`-th frame of each sequence and its last frame.
std::vector<Eigen::Index> strided_rows(const std::vector<int>& lengths, int stride, std::vector<int>& sub_lengths) {
  std::vector<Eigen::Index> rows;
  sub_lengths.clear();
  Eigen::Index start = 0;
  for (int len : lengths) {
    int count = 0;
    for (int t = 0; t < len; t += stride, ++count) rows.push_back(start + t);
    if ((len - 1) % stride != 0) {
      rows.push_back(start + len - 1);
      ++count;
    }
    sub_lengths.push_back(count);
    start += len;
  }
  return rows;
}

// Latent points for every frame from those of the strided frames (rows), linear in time inside each sequence.
Eigen::MatrixXd interpolate_rows(const Eigen::MatrixXd& Xs, const std::vector<Eigen::Index>& rows, Eigen::Index n) {
  Eigen::MatrixXd X(n, Xs.cols());
  for (size_t j = 0; j < rows.size(); ++j) {
    X.row(rows[j]) = Xs.row(static_cast<Eigen::Index>(j));
    // rows are increasing; a gap inside a sequence is filled linearly (sequence starts have no gap before them)
    if (j + 1 < rows.size()) {
      const Eigen::Index a = rows[j], b = rows[j + 1];
      for (Eigen::Index t = a + 1; t < b; ++t) {
        const double u = static_cast<double>(t - a) / static_cast<double>(b - a);
        X.row(t) = (1 - u) * Xs.row(static_cast<Eigen::Index>(j)) + u * Xs.row(static_cast<Eigen::Index>(j + 1));
      }
    }
  }
  return X;
}

// Dense support set from X, the mapping kernel and the scales: alpha = K_Y^-1 Y W and the reconstructions
// `fitted`, plus V = K_Y^-1 when with_variance (held-out checks project by least squares and skip it).
// Ya: the centred active columns [N][D']. profile_prior >= 0 first sets W to its closed form given X and the
// kernel (profiled_scale, as GpdmObjective does with profile_scales).
void prepare_dense_support(GpdmModel& m, const Eigen::MatrixXd& Ya, double profile_prior, bool with_variance) {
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

// Held-out early stopping (see GpdmConfig::validation_*): checks the model at a parameter vector and keeps
// the best one.
class HeldOutStopping {
 public:
  using ModelAt = std::function<GpdmModel(const Eigen::VectorXd&)>;
  HeldOutStopping(const Eigen::MatrixXd& poses, const GpdmConfig& config, GpdmTrainingReport& report,
                  Clock::time_point start, ModelAt model_at)
      : poses_(poses), config_(config), report_(report), start_(start), model_at_(std::move(model_at)) {}

  bool active() const { return poses_.rows() > 0; }
  const Eigen::VectorXd& best() const { return best_theta_; }
  double best_objective() const { return best_objective_; }
  int last_checked() const { return last_checked_; }

  // Returns false when training should stop.
  bool check(int iteration, double objective, const Eigen::VectorXd& theta) {
    const auto t0 = Clock::now();
    ValidationCheck c;
    c.iteration = iteration;
    c.objective = objective;
    // A point whose model cannot be built or scored (K_Y not positive definite in floating point) counts
    // as no improvement rather than ending the training.
    c.rms = std::numeric_limits<double>::infinity();
    try {
      const double rms = model_at_(theta).reconstruction_rms(poses_, config_.validation_projection_iterations,
                                                             std::max(1, config_.blas_threads));
      if (std::isfinite(rms)) c.rms = rms;
    } catch (const std::exception&) {
    }
    c.seconds = std::chrono::duration<double>(Clock::now() - start_).count();
    report_.validation_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    report_.validation.push_back(c);
    last_checked_ = iteration;
    const bool first = best_theta_.size() == 0;
    const bool beats_bar = first || c.rms < report_.best_validation_rms * (1 - config_.validation_min_improvement);
    // A small gain that misses the relative bar still moves the returned point, not the patience count.
    if (first || c.rms < report_.best_validation_rms) {
      best_theta_ = theta;
      best_objective_ = objective;
      report_.best_validation_iteration = iteration;
      report_.best_validation_rms = c.rms;
    }
    since_best_ = beats_bar ? 0 : since_best_ + 1;
    return since_best_ < config_.validation_patience;
  }

 private:
  const Eigen::MatrixXd& poses_;
  const GpdmConfig& config_;
  GpdmTrainingReport& report_;
  Clock::time_point start_;
  ModelAt model_at_;
  Eigen::VectorXd best_theta_;
  double best_objective_ = 0;
  int since_best_ = 0;
  int last_checked_ = -1;
};

// After L-BFGS: the last point is checked too when it was not (a tolerance, cap or the caller's callback
// stopped between checks), then the best check's point and objective are returned.
void finish_stopping(HeldOutStopping& stopping, optim::LbfgsResult& result) {
  if (!stopping.active() || result.cancelled) return;
  if (stopping.last_checked() != result.iterations) stopping.check(result.iterations, result.value, result.x);
  result.x = stopping.best();
  result.value = stopping.best_objective();
}
}  // namespace

GpdmModel GpdmModel::train(const Eigen::MatrixXd& Y, const std::vector<int>& sequence_lengths, const GpdmConfig& config,
                           const optim::IterationCallback& on_iteration, const Progress& progress,
                           GpdmTrainingReport* report, const Eigen::MatrixXd& validation_poses) {
  config.check();
  const auto start = Clock::now();
  if (Y.rows() < 3) throw std::invalid_argument("gpdm: need at least 3 training frames");
  if (!Y.allFinite()) throw std::invalid_argument("gpdm: Y contains NaN or infinity");
  if (validation_poses.rows() > 0 && (validation_poses.cols() != Y.cols() || !validation_poses.allFinite()))
    throw std::invalid_argument("gpdm: validation poses must be finite [M][D] with the training D");
  set_blas_threads(config.blas_threads);
  progress.update(0.0, "initialising");

  GpdmModel model;
  model.sequence_lengths = sequence_lengths;
  (void)make_dynamics_pairs(sequence_lengths, Y.rows());  // validates
  model.mean = Y.colwise().mean().transpose();
  const Eigen::MatrixXd Yc = Y.rowwise() - model.mean.transpose();
  model.scales = Eigen::VectorXd::Ones(Y.cols());
  Eigen::VectorXd sd = (Yc.colwise().squaredNorm() / static_cast<double>(Y.rows())).cwiseSqrt().transpose();
  for (Eigen::Index j = 0; j < Y.cols(); ++j)
    if (sd[j] > 1e-9 * std::max(1.0, sd.maxCoeff()) && sd[j] >= config.min_dimension_sd)
      model.active_dims.push_back(static_cast<int>(j));
  if (model.active_dims.empty()) throw std::invalid_argument("gpdm: every pose dimension is constant");
  const Eigen::MatrixXd Ya = active_columns(Yc, model.active_dims);
  const Eigen::Index da = Ya.cols(), q = config.latent_dim;
  if (q > da) throw std::invalid_argument("gpdm: latent_dim exceeds the number of non-constant pose dimensions");
  Eigen::VectorXd w0(da);
  for (Eigen::Index j = 0; j < da; ++j) w0[j] = 1.0 / sd[model.active_dims[static_cast<size_t>(j)]];

  const Eigen::MatrixXd X0 = pca_latent(Ya * w0.asDiagonal(), q);
  Kernel map;
  map.rbf_variance = 1.0;
  map.rbf_inverse_width = 1.0;
  map.has_bias = config.mapping_bias;
  map.bias = config.mapping_bias ? 0.1 : 0.0;
  map.noise_precision = 100.0;
  Kernel dyn;
  dyn.rbf_variance = 0.2;
  dyn.rbf_inverse_width = 1.0;
  dyn.has_linear = true;
  dyn.linear_variance = 1.0;
  dyn.noise_precision = 100.0;

  GpdmObjectiveOptions opt;
  opt.dynamics_weight = config.balanced ? static_cast<double>(da) / static_cast<double>(q) : config.dynamics_weight;
  opt.learn_scales = config.learn_scales;
  opt.profile_scales = config.profile_scales && config.inducing_points == 0;
  opt.fix_mapping_width = config.fix_latent_scale && config.inducing_points == 0;
  opt.fix_mapping_snr = config.mapping_snr > 0 && config.inducing_points == 0;
  opt.fix_dynamics_kernel = config.fix_dynamics_kernel && config.inducing_points == 0;
  if (opt.fix_mapping_snr) map.noise_precision = config.mapping_snr;

  optim::LbfgsParams lp;
  lp.max_iterations = config.max_iterations;
  lp.max_evaluations = config.max_evaluations;
  lp.gradient_tolerance = config.gradient_tolerance;
  lp.relative_decrease = config.relative_decrease;
  lp.past = config.relative_decrease_window;
  lp.history = config.lbfgs_history;
  GpdmTrainingReport rep;
  // Set per path below: the model at a parameter vector of the full-data objective.
  HeldOutStopping::ModelAt model_at;
  HeldOutStopping stopping(validation_poses, config, rep, start, [&](const Eigen::VectorXd& t) { return model_at(t); });
  auto log_cb = [&](const optim::IterationLog& l) {
    rep.log.push_back(l);
    rep.log.back().point = nullptr;  // points into the optimiser's state, gone after it returns
    bool keep_going = on_iteration ? on_iteration(l) : true;
    if (keep_going && stopping.active() && l.point && l.iteration % config.validation_interval == 0 &&
        !stopping.check(l.iteration, l.value, *l.point)) {
      rep.early_stopped = true;
      keep_going = false;
    }
    return keep_going;
  };
  const Progress opt_progress = progress.sub(0.02, 0.97);

  optim::LbfgsResult result;
  if (config.inducing_points > 0) {
    const Eigen::Index m = std::min<Eigen::Index>(config.inducing_points, Y.rows());
    SparseGpdmObjective objective(Ya, sequence_lengths, q, m, map, dyn, opt);
    const Eigen::MatrixXd Z0 = evenly_spaced_rows(X0, m);
    const Eigen::VectorXd theta0 = objective.pack(X0, Z0, Z0, map, dyn, w0);
    Eigen::VectorXd g(theta0.size());
    rep.initial_value = objective.evaluate(theta0, g);
    rep.buffer_bytes = static_cast<std::size_t>(Y.rows() * m * 8 * 8);  // ~8 [N][M] temporaries per GP term
    model_at = [&](const Eigen::VectorXd& theta) {
      GpdmModel at = model;
      Eigen::VectorXd w;
      objective.unpack(theta, at.X, at.inducing, at.inducing_dynamics, at.mapping, at.dynamics, w);
      for (Eigen::Index j = 0; j < da; ++j) at.scales[at.active_dims[static_cast<size_t>(j)]] = w[j];
      at.prepare_sparse(Y);
      return at;
    };
    if (stopping.active()) stopping.check(0, rep.initial_value, theta0);
    result = optim::minimize_lbfgs(objective, theta0, lp, log_cb, opt_progress);
    finish_stopping(stopping, result);
    Eigen::VectorXd w;
    objective.unpack(result.x, model.X, model.inducing, model.inducing_dynamics, model.mapping, model.dynamics, w);
    model.scales.setOnes();
    for (Eigen::Index j = 0; j < da; ++j) model.scales[model.active_dims[static_cast<size_t>(j)]] = w[j];
    progress.update(0.97, "preparing predictions");
    model.prepare_sparse(Y);
  } else {
    Eigen::MatrixXd X_init = X0;
    Kernel map_init = map;
    const Kernel& dyn_init = dyn;
    Eigen::VectorXd w_init = w0;
    bool cancelled_in_warm_start = false;
    Progress full_progress = opt_progress;
    std::vector<int> sub_lengths;
    const std::vector<Eigen::Index> rows =
        config.warm_start_stride > 1 ? strided_rows(sequence_lengths, config.warm_start_stride, sub_lengths)
                                     : std::vector<Eigen::Index>{};
    if (config.warm_start_stride > 1 && static_cast<Eigen::Index>(rows.size()) >= std::max<Eigen::Index>(3, q + 1) &&
        static_cast<Eigen::Index>(rows.size()) < Y.rows()) {
      const auto warm_start = Clock::now();
      const auto ns = static_cast<Eigen::Index>(rows.size());
      Eigen::MatrixXd Ys(ns, da), Xs(ns, q);
      for (Eigen::Index j = 0; j < ns; ++j) {
        Ys.row(j) = Ya.row(rows[static_cast<size_t>(j)]);
        Xs.row(j) = X0.row(rows[static_cast<size_t>(j)]);
      }
      GpdmObjective sub(Ys, sub_lengths, q, map, dyn, opt);
      optim::LbfgsParams lps = lp;
      if (config.warm_start_iterations > 0) lps.max_iterations = config.warm_start_iterations;
      const optim::LbfgsResult rs = optim::minimize_lbfgs(sub, sub.pack(Xs, map, dyn, w0), lps, on_iteration,
                                                          progress.sub(0.02, 0.2));
      // The dynamics kernel learned on k-frame steps does not fit 1-frame steps (its noise and linear
      // term are tuned to k times larger moves): the full stage restarts it from the default.
      Eigen::VectorXd ws;
      Kernel dyn_sub;
      sub.unpack(rs.x, Xs, map_init, dyn_sub, ws);
      if (opt.profile_scales) {
        Eigen::VectorXd g(rs.x.size());
        sub.evaluate(rs.x, g);
        ws = sub.scales();
      }
      if (config.learn_scales) w_init = ws;
      X_init = interpolate_rows(Xs, rows, Y.rows());
      rep.warm_start_frames = static_cast<int>(ns);
      rep.warm_start_iterations = rs.iterations;
      rep.warm_start_evaluations = rs.evaluations;
      rep.warm_start_seconds = std::chrono::duration<double>(Clock::now() - warm_start).count();
      cancelled_in_warm_start = rs.cancelled;
      full_progress = progress.sub(0.2, 0.97);
    }
    GpdmObjective objective(Ya, sequence_lengths, q, map, dyn, opt);
    const Eigen::VectorXd theta0 = objective.pack(X_init, map_init, dyn_init, w_init);
    Eigen::VectorXd g(theta0.size());
    rep.initial_value = objective.evaluate(theta0, g);
    rep.buffer_bytes = objective.buffer_bytes();
    // W in closed form (profile_scales) for the checks and the final model alike; -1 = use the unpacked W.
    const double profile_prior = opt.profile_scales ? 1.0 / (opt.scale_prior_width * opt.scale_prior_width) : -1.0;
    model_at = [&](const Eigen::VectorXd& theta) {
      GpdmModel at = model;
      Eigen::VectorXd w;
      objective.unpack(theta, at.X, at.mapping, at.dynamics, w);
      for (Eigen::Index j = 0; j < da; ++j) at.scales[at.active_dims[static_cast<size_t>(j)]] = w[j];
      prepare_dense_support(at, Ya, profile_prior, false);
      return at;
    };
    if (cancelled_in_warm_start) {
      result.x = theta0;
      result.value = rep.initial_value;
      result.cancelled = true;
      result.stop_reason = "cancelled";
    } else {
      if (stopping.active()) stopping.check(0, rep.initial_value, theta0);
      result = optim::minimize_lbfgs(objective, theta0, lp, log_cb, full_progress);
      finish_stopping(stopping, result);
    }
    Eigen::VectorXd w;
    objective.unpack(result.x, model.X, model.mapping, model.dynamics, w);
    model.scales.setOnes();
    for (Eigen::Index j = 0; j < da; ++j) model.scales[model.active_dims[static_cast<size_t>(j)]] = w[j];
    progress.update(0.97, "preparing predictions");
    prepare_dense_support(model, Ya, profile_prior, true);
  }
  rep.iterations = result.iterations;
  rep.evaluations = result.evaluations;
  rep.final_value = result.value;  // the returned check's value under early stopping
  rep.converged = result.converged;
  rep.cancelled = result.cancelled;
  rep.stop_reason = result.stop_reason;
  if (rep.early_stopped) {
    std::ostringstream why;
    why << "held-out error did not improve by " << 100 * config.validation_min_improvement << " % for "
        << config.validation_patience << " checks";
    rep.stop_reason = why.str();
  }
  if (stopping.active() && !result.cancelled)
    rep.stop_reason += "; returned iteration " + std::to_string(rep.best_validation_iteration) + " (best held-out)";
  rep.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (report) *report = std::move(rep);
  if (!result.cancelled) progress.update(1.0, "done");
  return model;
}

void GpdmModel::prepare_dense(const Eigen::MatrixXd& Y) {
  prepare_dense_support(*this, active_columns(Y.rowwise() - mean.transpose(), active_dims), -1.0, true);
}

void GpdmModel::prepare_sparse(const Eigen::MatrixXd& Y) {
  const Eigen::MatrixXd Ya = active_columns(Y.rowwise() - mean.transpose(), active_dims);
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

namespace {
Eigen::MatrixXd scalar(double v) { return Eigen::MatrixXd::Constant(1, 1, v); }
Eigen::MatrixXd kernel_array(const Kernel& k) {
  Eigen::MatrixXd a(1, 7);
  a << k.rbf_variance, k.rbf_inverse_width, k.linear_variance, k.bias, k.noise_precision, k.has_linear ? 1 : 0,
      k.has_bias ? 1 : 0;
  return a;
}
Kernel kernel_from(const Eigen::MatrixXd& a) {
  if (a.size() != 7) throw std::invalid_argument("gpdm from_arrays: kernel arrays must have 7 entries");
  Kernel k;
  k.rbf_variance = a(0);
  k.rbf_inverse_width = a(1);
  k.linear_variance = a(2);
  k.bias = a(3);
  k.noise_precision = a(4);
  k.has_linear = a(5) != 0;
  k.has_bias = a(6) != 0;
  return k;
}
template <class V>
Eigen::MatrixXd int_row(const V& v) {
  Eigen::MatrixXd a(1, static_cast<Eigen::Index>(v.size()));
  for (size_t i = 0; i < v.size(); ++i) a(0, static_cast<Eigen::Index>(i)) = v[i];
  return a;
}
std::vector<int> ints(const Eigen::MatrixXd& a) {
  std::vector<int> v;
  for (Eigen::Index i = 0; i < a.size(); ++i) v.push_back(static_cast<int>(std::lround(a.data()[i])));
  return v;
}
}  // namespace

std::map<std::string, Eigen::MatrixXd> GpdmModel::arrays() const {
  std::map<std::string, Eigen::MatrixXd> a;
  a["gpdm.mean"] = mean.transpose();
  a["gpdm.scales"] = scales.transpose();
  a["gpdm.active_dims"] = int_row(active_dims);
  a["gpdm.X"] = X;
  a["gpdm.sequence_lengths"] = int_row(sequence_lengths);
  a["gpdm.mapping_kernel"] = kernel_array(mapping);
  a["gpdm.dynamics_kernel"] = kernel_array(dynamics);
  a["gpdm.inducing"] = inducing;
  a["gpdm.inducing_dynamics"] = inducing_dynamics;
  a["gpdm.support"] = support;
  a["gpdm.alpha"] = alpha;
  a["gpdm.variance_matrix"] = variance_matrix;
  a["gpdm.fitted"] = fitted;
  a["gpdm.format_version"] = scalar(1);
  return a;
}

GpdmModel GpdmModel::from_arrays(const std::map<std::string, Eigen::MatrixXd>& a) {
  auto get = [&](const char* name) -> const Eigen::MatrixXd& {
    auto it = a.find(name);
    if (it == a.end()) throw std::invalid_argument(std::string("gpdm from_arrays: missing array ") + name);
    return it->second;
  };
  if (get("gpdm.format_version")(0) != 1) throw std::invalid_argument("gpdm from_arrays: unknown format version");
  GpdmModel m;
  m.mean = get("gpdm.mean").transpose();
  m.scales = get("gpdm.scales").transpose();
  m.active_dims = ints(get("gpdm.active_dims"));
  m.X = get("gpdm.X");
  m.sequence_lengths = ints(get("gpdm.sequence_lengths"));
  m.mapping = kernel_from(get("gpdm.mapping_kernel"));
  m.dynamics = kernel_from(get("gpdm.dynamics_kernel"));
  m.inducing = get("gpdm.inducing");
  m.inducing_dynamics = get("gpdm.inducing_dynamics");
  m.support = get("gpdm.support");
  m.alpha = get("gpdm.alpha");
  m.variance_matrix = get("gpdm.variance_matrix");
  m.fitted = get("gpdm.fitted");
  const Eigen::Index d = m.mean.size();
  if (m.scales.size() != d || m.support.cols() != m.X.cols() || m.alpha.rows() != m.support.rows() ||
      m.alpha.cols() != static_cast<Eigen::Index>(m.active_dims.size()) ||
      m.variance_matrix.rows() != m.support.rows() || m.variance_matrix.cols() != m.support.rows())
    throw std::invalid_argument("gpdm from_arrays: inconsistent array shapes");
  for (int j : m.active_dims)
    if (j < 0 || j >= d) throw std::invalid_argument("gpdm from_arrays: active_dims out of range");
  return m;
}

}  // namespace coverbal::gp
