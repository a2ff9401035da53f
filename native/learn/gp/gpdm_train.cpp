// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/gpdm_train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "common/subsample.h"
#include "learn/gp/gpdm_objective.h"
#include "learn/gp/linalg.h"
#include "learn/gp/pca.h"
#include "learn/gp/sparse_gpdm_objective.h"

namespace coverbal::gp {

void GpdmConfig::check() const {
  if (latent_dim < 1) throw std::invalid_argument("gpdm: latent_dim must be >= 1");
  if (!(dynamics_weight >= 0)) throw std::invalid_argument("gpdm: dynamics_weight must be >= 0");
  if (inducing_points < kAutomaticSize) throw std::invalid_argument("gpdm: inducing_points must be >= 0 (or -1: by size)");
  lbfgs.check();
  if (blas_threads < 0) throw std::invalid_argument("gpdm: blas_threads must be >= 0");
  if (!(min_dimension_sd >= 0)) throw std::invalid_argument("gpdm: min_dimension_sd must be >= 0");
  if (warm_start_stride < 0 || warm_start_iterations < 0)
    throw std::invalid_argument("gpdm: warm_start_stride and warm_start_iterations must be >= 0");
  if (!(mapping_snr >= 0)) throw std::invalid_argument("gpdm: mapping_snr must be >= 0");
  if (profile_scales && !learn_scales) throw std::invalid_argument("gpdm: profile_scales needs learn_scales");
  if (validation.interval < 1 || validation.projection_iterations < 0)
    throw std::invalid_argument("gpdm: validation interval must be >= 1 and projection_iterations >= 0");
  try {
    validation.rule.check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("gpdm validation: ") + e.what());
  }
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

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

// Where training starts: the model's fixed parts (mean, active dimensions), the centred active poses, the
// PCA latent points, W from the inverse standard deviations and the default kernels.
struct Start {
  GpdmModel base;         // mean, active_dims, sequence_lengths, scales = 1
  Eigen::MatrixXd Ya;     // [N][D'] centred active columns
  Eigen::MatrixXd X0;     // [N][Q]
  Eigen::VectorXd w0;     // [D']
  Kernel map, dyn;
  GpdmObjectiveOptions options;
};

Start make_start(const Eigen::MatrixXd& Y, const std::vector<int>& sequence_lengths, const GpdmConfig& config,
                 bool dense) {
  Start s;
  GpdmModel& model = s.base;
  model.sequence_lengths = sequence_lengths;
  (void)make_dynamics_pairs(sequence_lengths, Y.rows());  // validates
  model.mean = Y.colwise().mean().transpose();
  const Eigen::MatrixXd Yc = Y.rowwise() - model.mean.transpose();
  model.scales = Eigen::VectorXd::Ones(Y.cols());
  const Eigen::VectorXd sd = (Yc.colwise().squaredNorm() / static_cast<double>(Y.rows())).cwiseSqrt().transpose();
  for (Eigen::Index j = 0; j < Y.cols(); ++j)
    if (sd[j] > 1e-9 * std::max(1.0, sd.maxCoeff()) && sd[j] >= config.min_dimension_sd)
      model.active_dims.push_back(static_cast<int>(j));
  if (model.active_dims.empty()) throw std::invalid_argument("gpdm: every pose dimension is constant");
  s.Ya = model.active_columns(Y);
  const Eigen::Index da = s.Ya.cols(), q = config.latent_dim;
  if (q > da) throw std::invalid_argument("gpdm: latent_dim exceeds the number of non-constant pose dimensions");
  s.w0.resize(da);
  for (Eigen::Index j = 0; j < da; ++j) s.w0[j] = 1.0 / sd[model.active_dims[static_cast<size_t>(j)]];
  s.X0 = pca_latent(s.Ya * s.w0.asDiagonal(), q);

  s.map.rbf_variance = 1.0;
  s.map.rbf_inverse_width = 1.0;
  s.map.has_bias = config.mapping_bias;
  s.map.bias = config.mapping_bias ? 0.1 : 0.0;
  s.map.noise_precision = 100.0;
  s.dyn.rbf_variance = 0.2;
  s.dyn.rbf_inverse_width = 1.0;
  s.dyn.has_linear = true;
  s.dyn.linear_variance = 1.0;
  s.dyn.noise_precision = 100.0;

  GpdmObjectiveOptions& opt = s.options;
  opt.dynamics_weight = config.balanced ? static_cast<double>(da) / static_cast<double>(q) : config.dynamics_weight;
  opt.learn_scales = config.learn_scales;
  opt.profile_scales = config.profile_scales && dense;
  opt.fix_mapping_width = config.fix_latent_scale && dense;
  opt.fix_mapping_snr = config.mapping_snr > 0 && dense;
  opt.fix_dynamics_kernel = config.fix_dynamics_kernel && dense;
  if (opt.fix_mapping_snr) s.map.noise_precision = config.mapping_snr;
  return s;
}

// The posterior over a parameter vector theta, and the way back from theta to a model.
class Problem {
 public:
  virtual ~Problem() = default;
  virtual optim::Objective& objective() = 0;
  virtual std::size_t buffer_bytes() const = 0;
  // Unpacks theta into `model` (latent points, kernels, inducing points, W) and builds its prediction support
  // (with_variance: also V, for the returned model; the held-out checks need means only).
  virtual void write(const Eigen::VectorXd& theta, GpdmModel& model, bool with_variance) const = 0;
};

class DenseProblem final : public Problem {
 public:
  DenseProblem(const Start& s, const std::vector<int>& lengths, Eigen::Index q)
      : Ya_(s.Ya),
        objective_(s.Ya, lengths, q, s.map, s.dyn, s.options),
        // W in closed form (profile_scales) for the checks and the final model alike; -1 = the unpacked W.
        profile_prior_(s.options.profile_scales
                           ? 1.0 / (s.options.scale_prior_width * s.options.scale_prior_width) : -1.0) {}
  optim::Objective& objective() override { return objective_; }
  std::size_t buffer_bytes() const override { return objective_.buffer_bytes(); }
  Eigen::VectorXd pack(const Eigen::MatrixXd& X, const Kernel& map, const Kernel& dyn, const Eigen::VectorXd& w) const {
    return objective_.pack(X, map, dyn, w);
  }
  void write(const Eigen::VectorXd& theta, GpdmModel& model, bool with_variance) const override {
    Eigen::VectorXd w;
    objective_.unpack(theta, model.X, model.mapping, model.dynamics, w);
    model.set_active_scales(w);
    model.prepare_dense_support(Ya_, profile_prior_, with_variance);
  }

 private:
  const Eigen::MatrixXd& Ya_;
  GpdmObjective objective_;
  double profile_prior_;
};

class SparseProblem final : public Problem {
 public:
  SparseProblem(const Start& s, const Eigen::MatrixXd& Y, const std::vector<int>& lengths, Eigen::Index q,
                Eigen::Index m)
      : Y_(Y), objective_(s.Ya, lengths, q, m, s.map, s.dyn, s.options), m_(m) {}
  optim::Objective& objective() override { return objective_; }
  // ~8 [N][M] temporaries per GP term
  std::size_t buffer_bytes() const override { return static_cast<std::size_t>(Y_.rows() * m_ * 8 * 8); }
  Eigen::VectorXd pack(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Z, const Kernel& map, const Kernel& dyn,
                       const Eigen::VectorXd& w) const {
    return objective_.pack(X, Z, Z, map, dyn, w);
  }
  void write(const Eigen::VectorXd& theta, GpdmModel& model, bool) const override {
    Eigen::VectorXd w;
    objective_.unpack(theta, model.X, model.inducing, model.inducing_dynamics, model.mapping, model.dynamics, w);
    model.set_active_scales(w);
    model.prepare_sparse(Y_);
  }

 private:
  const Eigen::MatrixXd& Y_;
  SparseGpdmObjective objective_;
  Eigen::Index m_;
};

// Warm start (dense, warm_start_stride > 1): trains on a strided subset from the PCA start, then carries its
// latent points (interpolated in time), mapping kernel and W to the full problem. Returns false when the
// subset is too small or not a subset; `cancelled` says the caller cancelled inside it.
bool warm_start(const Start& s, const std::vector<int>& lengths, const GpdmConfig& config,
                const optim::IterationCallback& on_iteration, const Progress& progress, Eigen::MatrixXd& X_init,
                Kernel& map_init, Eigen::VectorXd& w_init, GpdmTrainingReport& rep, bool& cancelled) {
  const Eigen::Index n = s.Ya.rows(), q = config.latent_dim;
  std::vector<int> sub_lengths;
  const std::vector<Eigen::Index> rows = strided_rows(lengths, config.warm_start_stride, sub_lengths);
  const auto ns = static_cast<Eigen::Index>(rows.size());
  if (ns < std::max<Eigen::Index>(3, q + 1) || ns >= n) return false;
  const auto t0 = Clock::now();
  Eigen::MatrixXd Ys(ns, s.Ya.cols()), Xs(ns, q);
  for (Eigen::Index j = 0; j < ns; ++j) {
    Ys.row(j) = s.Ya.row(rows[static_cast<size_t>(j)]);
    Xs.row(j) = s.X0.row(rows[static_cast<size_t>(j)]);
  }
  GpdmObjective sub(Ys, sub_lengths, q, s.map, s.dyn, s.options);
  optim::LbfgsParams lp = config.lbfgs;
  if (config.warm_start_iterations > 0) lp.max_iterations = config.warm_start_iterations;
  const optim::LbfgsResult rs = optim::minimize_lbfgs(sub, sub.pack(Xs, s.map, s.dyn, s.w0), lp, on_iteration, progress);
  // The dynamics kernel learned on k-frame steps does not fit 1-frame steps (its noise and linear term are
  // tuned to k times larger moves): the full stage restarts it from the default.
  Eigen::VectorXd ws;
  Kernel dyn_sub;
  sub.unpack(rs.x, Xs, map_init, dyn_sub, ws);
  if (s.options.profile_scales) {
    Eigen::VectorXd g(rs.x.size());
    sub.evaluate(rs.x, g);
    ws = sub.scales();
  }
  if (config.learn_scales) w_init = ws;
  X_init = interpolate_rows(Xs, rows, n);
  rep.warm_start_frames = static_cast<int>(ns);
  rep.warm_start_iterations = rs.iterations;
  rep.warm_start_evaluations = rs.evaluations;
  rep.warm_start_seconds = seconds_since(t0);
  cancelled = rs.cancelled;
  return true;
}

// Held-out checks (GpdmValidation): scores the model at theta, records the check in the report and feeds the
// early-stopping rule.
class HeldOutChecks {
 public:
  HeldOutChecks(const Eigen::MatrixXd& poses, const GpdmConfig& config, const Problem& problem, const GpdmModel& base,
                GpdmTrainingReport& report, Clock::time_point start)
      : poses_(poses), config_(config), problem_(problem), base_(base), report_(report), start_(start),
        stopping_(config.validation.rule) {}

  bool active() const { return poses_.rows() > 0; }
  const optim::EarlyStopping& stopping() const { return stopping_; }

  // Returns false when training should stop.
  bool check(int iteration, double objective, const Eigen::VectorXd& theta) {
    const auto t0 = Clock::now();
    ValidationCheck c;
    c.iteration = iteration;
    c.objective = objective;
    // A point whose model cannot be built or scored (K_Y not positive definite in floating point) counts as
    // no improvement rather than ending the training.
    c.rms = std::numeric_limits<double>::infinity();
    try {
      GpdmModel at = base_;
      problem_.write(theta, at, false);
      const double rms = at.reconstruction_rms(poses_, config_.validation.projection_iterations,
                                               std::max(1, config_.blas_threads));
      if (std::isfinite(rms)) c.rms = rms;
    } catch (const std::exception&) {
    }
    c.seconds = seconds_since(start_);
    report_.validation_seconds += seconds_since(t0);
    report_.validation.push_back(c);
    const bool go_on = stopping_.record(iteration, c.rms, theta, objective);
    if (stopping_.has_best()) {
      report_.best_validation_iteration = stopping_.best_iteration();
      report_.best_validation_rms = stopping_.best_score();
    }
    return go_on;
  }

  // After L-BFGS: the last point is checked too when it was not (a tolerance, cap or the caller's callback
  // stopped between checks), then the best check's point and objective replace the optimiser's.
  void finish(optim::LbfgsResult& result) {
    if (!active() || result.cancelled) return;
    if (stopping_.last_iteration() != result.iterations) check(result.iterations, result.value, result.x);
    if (!stopping_.has_best()) return;  // no check could be scored: keep the optimiser's point
    result.x = stopping_.best_point();
    result.value = stopping_.best_objective();
  }

 private:
  const Eigen::MatrixXd& poses_;
  const GpdmConfig& config_;
  const Problem& problem_;
  const GpdmModel& base_;
  GpdmTrainingReport& report_;
  Clock::time_point start_;
  optim::EarlyStopping stopping_;
};

}  // namespace

GpdmModel train_gpdm(const Eigen::MatrixXd& Y, const std::vector<int>& sequence_lengths, const GpdmConfig& config,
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

  const int inducing = config.resolved_inducing_points(Y.rows());
  const Start s = make_start(Y, sequence_lengths, config, inducing == 0);
  const Eigen::Index q = config.latent_dim;
  GpdmTrainingReport rep;

  // The start of the full-data stage: PCA, or the warm start's result (dense only).
  Eigen::MatrixXd X_init = s.X0;
  Kernel map_init = s.map;
  Eigen::VectorXd w_init = s.w0;
  bool cancelled = false;
  Progress full_progress = progress.sub(0.02, 0.97);
  if (inducing == 0 && config.warm_start_stride > 1 &&
      warm_start(s, sequence_lengths, config, on_iteration, progress.sub(0.02, 0.2), X_init, map_init, w_init, rep,
                 cancelled))
    full_progress = progress.sub(0.2, 0.97);

  std::unique_ptr<Problem> problem;
  Eigen::VectorXd theta0;
  if (inducing > 0) {
    const Eigen::Index m = std::min<Eigen::Index>(inducing, Y.rows());
    auto sparse = std::make_unique<SparseProblem>(s, Y, sequence_lengths, q, m);
    // Inducing points for both GPs: evenly spaced frames of the PCA start.
    theta0 = sparse->pack(X_init, X_init(evenly_spaced_indices(X_init.rows(), m), Eigen::all), map_init, s.dyn, w_init);
    problem = std::move(sparse);
  } else {
    auto dense = std::make_unique<DenseProblem>(s, sequence_lengths, q);
    theta0 = dense->pack(X_init, map_init, s.dyn, w_init);
    problem = std::move(dense);
  }
  {
    Eigen::VectorXd g(theta0.size());
    rep.initial_value = problem->objective().evaluate(theta0, g);
  }
  rep.buffer_bytes = problem->buffer_bytes();

  HeldOutChecks checks(validation_poses, config, *problem, s.base, rep, start);
  auto log_cb = [&](const optim::IterationLog& l) {
    rep.log.push_back(l);
    rep.log.back().point = nullptr;  // points into the optimiser's state, gone after it returns
    bool keep_going = on_iteration ? on_iteration(l) : true;
    if (keep_going && checks.active() && l.point && l.iteration % config.validation.interval == 0 &&
        !checks.check(l.iteration, l.value, *l.point)) {
      rep.early_stopped = true;
      keep_going = false;
    }
    return keep_going;
  };

  optim::LbfgsResult result;
  if (cancelled) {
    result.x = theta0;
    result.value = rep.initial_value;
    result.cancelled = true;
    result.stop_reason = "cancelled";
  } else {
    if (checks.active()) checks.check(0, rep.initial_value, theta0);
    result = optim::minimize_lbfgs(problem->objective(), theta0, config.lbfgs, log_cb, full_progress);
    checks.finish(result);
  }
  GpdmModel model = s.base;
  progress.update(0.97, "preparing predictions");
  problem->write(result.x, model, true);

  rep.iterations = result.iterations;
  rep.evaluations = result.evaluations;
  rep.final_value = result.value;  // the returned check's value under early stopping
  rep.converged = result.converged;
  rep.cancelled = result.cancelled;
  rep.stop_reason = result.stop_reason;
  if (rep.early_stopped) {
    std::ostringstream why;
    why << "held-out error did not improve by " << 100 * config.validation.rule.min_improvement << " % for "
        << config.validation.rule.patience << " checks";
    rep.stop_reason = why.str();
  }
  if (checks.active() && !result.cancelled)
    rep.stop_reason += "; returned iteration " + std::to_string(rep.best_validation_iteration) + " (best held-out)";
  rep.seconds = seconds_since(start);
  if (report) *report = std::move(rep);
  if (!result.cancelled) progress.update(1.0, "done");
  return model;
}

}  // namespace coverbal::gp
