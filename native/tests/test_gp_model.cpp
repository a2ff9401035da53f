// SPDX-License-Identifier: GPL-3.0-or-later
// GPDM training on synthetic data with known structure: a noisy 3-D curve embedded nonlinearly in 30-D.
// Reconstruction below the noise level, smoother latent paths with the dynamics term than without,
// projection, prediction variance vs a direct formula, model arrays round trip, cancellation, sparse model,
// held-out early stopping.
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include "learn/gp/gpdm.h"
#include "learn/gp/gpdm_train.h"
#include "learn/gp/pca.h"
#include "portable_random.h"

using namespace coverbal;
using namespace coverbal::gp;

namespace {

struct Synthetic {
  Eigen::MatrixXd clean, noisy;  // [N][30]
  std::vector<int> lengths;
  double noise = 0.05;
};

// Two takes along a closed 3-D curve (a trefoil-like loop), mapped into 30-D by a fixed random smooth map.
Synthetic make_synthetic(int n1, int n2, unsigned seed) {
  std::mt19937 rng(seed);
  coverbal::testing::normal_distribution<double> g(0.0, 1.0);
  const int D = 30;
  Eigen::MatrixXd A(D, 3), B(D, 3);
  Eigen::VectorXd c(D);
  for (int i = 0; i < D; ++i) {
    for (int j = 0; j < 3; ++j) {
      A(i, j) = g(rng);
      B(i, j) = 0.5 * g(rng);
    }
    c[i] = g(rng);
  }
  Synthetic s;
  s.lengths = {n1, n2};
  const int n = n1 + n2;
  s.clean.resize(n, D);
  int row = 0;
  for (int take = 0; take < 2; ++take) {
    const int len = take == 0 ? n1 : n2;
    const double phase = take == 0 ? 0.0 : 1.3;
    for (int t = 0; t < len; ++t, ++row) {
      const double u = phase + 2 * M_PI * t / 90.0;
      Eigen::Vector3d z(std::sin(u) + 2 * std::sin(2 * u), std::cos(u) - 2 * std::cos(2 * u), -std::sin(3 * u));
      z *= 0.4;
      s.clean.row(row) = ((A * z).array().sin() + (B * z).array() + c.array()).transpose();
    }
  }
  s.noisy = s.clean;
  for (Eigen::Index i = 0; i < s.noisy.size(); ++i) s.noisy.data()[i] += s.noise * g(rng);
  return s;
}

double rms(const Eigen::MatrixXd& a) { return std::sqrt(a.squaredNorm() / static_cast<double>(a.size())); }

GpdmConfig small_config() {
  GpdmConfig c;
  c.latent_dim = 3;
  c.lbfgs.max_iterations = 150;
  c.blas_threads = 1;
  return c;
}

}  // namespace

TEST(GpdmModel, PcaLatentRecoversLinearSubspace) {
  std::mt19937 rng(4);
  coverbal::testing::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd Z(50, 2), A(2, 6);
  for (Eigen::Index i = 0; i < Z.size(); ++i) Z.data()[i] = g(rng);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  Eigen::MatrixXd Y = Z * A;
  Y = Y.rowwise() - Y.colwise().mean();
  const Eigen::MatrixXd X = pca_latent(Y, 2);
  // Y lies in span(X): least-squares residual ~ 0
  const Eigen::MatrixXd coef = X.colPivHouseholderQr().solve(Y);
  EXPECT_LT(rms(X * coef - Y), 1e-10);
  EXPECT_NEAR((X.col(0).squaredNorm() / 49.0), 1.0, 1e-9);
}

TEST(GpdmModel, ReconstructsBelowNoiseAndDynamicsSmoothsTheLatentPath) {
  const Synthetic s = make_synthetic(90, 70, 1);
  GpdmTrainingReport with_report, without_report;
  GpdmConfig config = small_config();
  const GpdmModel with = train_gpdm(s.noisy, s.lengths, config, {}, {}, &with_report);
  config.dynamics_weight = 0;
  const GpdmModel without = train_gpdm(s.noisy, s.lengths, config, {}, {}, &without_report);

  const double err_with = rms(with.fitted - s.clean), err_without = rms(without.fitted - s.clean);
  std::cout << "reconstruction rms vs clean: GPDM " << err_with << ", GPLVM " << err_without << " (noise "
            << s.noise << "); iterations " << with_report.iterations << " / " << without_report.iterations
            << ", seconds " << with_report.seconds << " / " << without_report.seconds << "\n";
  EXPECT_LT(err_with, s.noise);
  EXPECT_LT(err_without, s.noise);
  EXPECT_LT(with_report.final_value, with_report.initial_value);

  const StepStatistics a = step_statistics(with.X, s.lengths), b = step_statistics(without.X, s.lengths);
  // Compare shape, not scale: step spread relative to the mean step, and bending per step.
  std::cout << "steps GPDM  mean " << a.mean << " median " << a.median << " p95 " << a.p95 << " max " << a.max
            << " accel/step " << a.mean_acceleration_ratio << "\n"
            << "steps GPLVM mean " << b.mean << " median " << b.median << " p95 " << b.p95 << " max " << b.max
            << " accel/step " << b.mean_acceleration_ratio << "\n";
  EXPECT_LT(a.max / a.mean, b.max / b.mean);
  EXPECT_LT(a.mean_acceleration_ratio, b.mean_acceleration_ratio);
}

TEST(GpdmModel, VarianceMatchesDirectFormulaAndProjectionRecoversTrainingPoints) {
  const Synthetic s = make_synthetic(50, 40, 2);
  GpdmConfig config = small_config();
  config.lbfgs.max_iterations = 60;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config);
  // direct: s2(x) = k(x,x) + 1/beta3 - k^T K^-1 k, per dimension / w_d^2
  const Eigen::MatrixXd K = train_kernel(m.mapping, m.X);
  Eigen::MatrixXd xs = m.X.topRows(3);
  xs.row(2) = 0.5 * (m.X.row(10) + m.X.row(11));
  const Eigen::MatrixXd Ks = cross_kernel(m.mapping, xs, m.X);
  const Eigen::MatrixXd var = m.predict_variance(xs);
  const Eigen::MatrixXd mean = m.predict_mean(xs);
  for (Eigen::Index i = 0; i < xs.rows(); ++i) {
    const double s2 = m.mapping.diagonal(xs.row(i).transpose()) + 1 / m.mapping.noise_precision -
                      Ks.row(i) * K.llt().solve(Ks.row(i).transpose());
    for (Eigen::Index d = 0; d < 30; ++d) EXPECT_NEAR(var(i, d), s2 / std::pow(m.scales[d], 2), 1e-6 * var(i, d));  // s2 = O(1) - O(1)
  }
  // Projecting a training reconstruction lands next to that frame's latent point (the optimum trades a
  // little reconstruction for lower predictive variance, so not exactly on it).
  const double mean_step = step_statistics(m.X, m.sequence_lengths).mean;
  for (Eigen::Index i : {5, 33, 70}) {
    const Eigen::VectorXd y = m.fitted.row(i).transpose();
    const Eigen::VectorXd x = m.project(y, 100, true);
    const Eigen::VectorXd back = m.predict_mean(x.transpose()).row(0).transpose();
    EXPECT_LT((back - y).norm() / y.norm(), 1e-2) << "frame " << i;
    EXPECT_LT((x - m.X.row(i).transpose()).norm(), 0.5 * mean_step) << "frame " << i;
  }
  // The projection objective's analytic gradient vs finite differences, at a few latent points.
  for (bool use_variance : {false, true})
  for (Eigen::Index i : {3, 20, 61}) {
    ProjectionObjective po(m, s.noisy.row(20).transpose(), use_variance);
    const Eigen::VectorXd x0 = m.X.row(i).transpose() * 1.3;
    Eigen::VectorXd g(x0.size());
    po.evaluate(x0, g);
    // s2(x) = k(x,x) + noise - k^T V k is a small difference of O(1) terms, so f carries ~1e-10 relative
    // rounding noise: a 1e-6 step amplifies it past 1e-4; a 1e-4 step (truncation error ~h^2) does not.
    const Eigen::VectorXd fd = optim::finite_difference_gradient(po, x0, 1e-4);
    EXPECT_LT((g - fd).norm() / fd.norm(), 1e-4) << g.transpose() << " vs " << fd.transpose();
  }
  // A noisy training pose projects (least squares) to a point reconstructing it within the noise level,
  // at least as well as the nearest-neighbour start.
  for (Eigen::Index i : {20, 45}) {
    const Eigen::VectorXd y = s.noisy.row(i).transpose();
    const Eigen::VectorXd x = m.project(y), x0 = m.project(y, 0);
    const double e = rms(m.predict_mean(x.transpose()) - y.transpose()), e0 = rms(m.predict_mean(x0.transpose()) - y.transpose());
    EXPECT_LE(e, e0 + 1e-12);
    EXPECT_LT(rms(m.predict_mean(x.transpose()) - s.clean.row(i)), s.noise);
  }
}

TEST(GpdmModel, ArraysRoundTripGivesIdenticalPredictions) {
  const Synthetic s = make_synthetic(30, 30, 3);
  GpdmConfig config = small_config();
  config.lbfgs.max_iterations = 20;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config);
  const GpdmModel r = GpdmModel::from_arrays(m.arrays());
  const Eigen::MatrixXd xs = m.X.topRows(5) * 1.1;
  EXPECT_EQ((m.predict_mean(xs) - r.predict_mean(xs)).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((m.predict_variance(xs) - r.predict_variance(xs)).cwiseAbs().maxCoeff(), 0.0);
  auto a = m.arrays();
  a.erase("gpdm.alpha");
  EXPECT_THROW(GpdmModel::from_arrays(a), std::invalid_argument);
}

TEST(GpdmModel, ConstantDimensionsArePassedThrough) {
  Synthetic s = make_synthetic(30, 30, 5);
  s.noisy.col(4).setConstant(2.5);
  GpdmConfig config = small_config();
  config.lbfgs.max_iterations = 20;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config);
  EXPECT_EQ(m.active_dims.size(), 29u);
  const Eigen::MatrixXd mean = m.predict_mean(m.X.topRows(4));
  EXPECT_TRUE((mean.col(4).array() == 2.5).all());
  EXPECT_TRUE((m.predict_variance(m.X.topRows(4)).col(4).array() == 0.0).all());
}

TEST(GpdmModel, NearStaticDimensionsBelowThresholdAreNotModelled) {
  Synthetic s = make_synthetic(30, 30, 9);
  s.noisy.col(7) = (1.0 + 1e-3 * s.noisy.col(7).array()).matrix();  // sd ~ 1e-3
  GpdmConfig config = small_config();
  config.lbfgs.max_iterations = 10;
  config.min_dimension_sd = 0.01;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config);
  EXPECT_EQ(m.active_dims.size(), 29u);
  EXPECT_NEAR(m.predict_mean(m.X.topRows(1))(0, 7), s.noisy.col(7).mean(), 1e-12);
  config.min_dimension_sd = 0;
  EXPECT_EQ(train_gpdm(s.noisy, s.lengths, config).active_dims.size(), 30u);
}

TEST(GpdmModel, CancelReturnsBestPointSoFar) {
  const Synthetic s = make_synthetic(40, 30, 6);
  int calls = 0;
  Progress progress([&](double, const std::string& stage) { return !(stage == "optimising" && ++calls >= 3); });
  GpdmTrainingReport report;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, small_config(), {}, progress, &report);
  EXPECT_TRUE(report.cancelled);
  EXPECT_EQ(report.iterations, 3);
  EXPECT_LT(report.final_value, report.initial_value);
  EXPECT_EQ(m.X.rows(), 70);
  EXPECT_EQ(m.fitted.rows(), 70);  // usable model
}

// Warm start on every 3rd frame (plus each take's last), then all frames; W in closed form.
TEST(GpdmModel, WarmStartAndProfiledScalesReconstructBelowNoise) {
  const Synthetic s = make_synthetic(90, 70, 1);
  GpdmConfig config = small_config();
  config.warm_start_stride = 3;
  config.profile_scales = true;
  GpdmTrainingReport report;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config, {}, {}, &report);
  std::cout << "warm start: " << report.warm_start_frames << " frames, " << report.warm_start_iterations
            << " + " << report.iterations << " iterations; reconstruction rms " << rms(m.fitted - s.clean) << "\n";
  EXPECT_EQ(report.warm_start_frames, 31 + 24);  // 0, 3, ..., 87, 89 and 0, 3, ..., 69
  EXPECT_GT(report.warm_start_iterations, 0);
  EXPECT_LT(rms(m.fitted - s.clean), s.noise);
  EXPECT_LE(report.final_value, report.initial_value);
  // W is the closed form at the trained X: every scale positive and finite, and differs from 1/sd
  EXPECT_TRUE(m.scales.allFinite());
  EXPECT_GT(m.scales.minCoeff(), 0.0);
}

TEST(GpdmModel, SparseModelReconstructsBelowNoise) {
  const Synthetic s = make_synthetic(90, 70, 7);
  GpdmConfig config = small_config();
  config.inducing_points = 25;
  GpdmTrainingReport report;
  const GpdmModel m = train_gpdm(s.noisy, s.lengths, config, {}, {}, &report);
  std::cout << "sparse (M=25) reconstruction rms " << rms(m.fitted - s.clean) << " in " << report.seconds
            << " s, " << report.iterations << " iterations\n";
  EXPECT_EQ(m.inducing.rows(), 25);
  EXPECT_LT(rms(m.fitted - s.clean), s.noise);
  const GpdmModel r = GpdmModel::from_arrays(m.arrays());
  EXPECT_EQ((m.predict_mean(m.X) - r.predict_mean(r.X)).cwiseAbs().maxCoeff(), 0.0);
}

namespace {
// Even frames of each take train (noisy), odd frames are held out (clean poses between training frames).
struct Split {
  Eigen::MatrixXd train, held_out;
  std::vector<int> lengths;
};
Split split_even_odd(const Synthetic& s) {
  Split out;
  std::vector<Eigen::Index> even, odd;
  Eigen::Index row = 0;
  for (int len : s.lengths) {
    int kept = 0;
    for (int t = 0; t < len; ++t, ++row) {
      if (t % 2 == 0) {
        even.push_back(row);
        ++kept;
      } else {
        odd.push_back(row);
      }
    }
    out.lengths.push_back(kept);
  }
  out.train.resize(static_cast<Eigen::Index>(even.size()), s.noisy.cols());
  out.held_out.resize(static_cast<Eigen::Index>(odd.size()), s.noisy.cols());
  for (size_t i = 0; i < even.size(); ++i) out.train.row(static_cast<Eigen::Index>(i)) = s.noisy.row(even[i]);
  for (size_t i = 0; i < odd.size(); ++i) out.held_out.row(static_cast<Eigen::Index>(i)) = s.clean.row(odd[i]);
  return out;
}

void expect_best_check_returned(const GpdmModel& m, const GpdmTrainingReport& r, const Eigen::MatrixXd& held_out,
                                const GpdmConfig& c) {
  ASSERT_GE(r.validation.size(), 2u);
  EXPECT_EQ(r.validation.front().iteration, 0);
  double best = std::numeric_limits<double>::infinity();
  for (const ValidationCheck& v : r.validation) best = std::min(best, v.rms);
  EXPECT_EQ(r.best_validation_rms, best);
  // The returned model is the one of the best check: its held-out error is that check's, to rounding.
  EXPECT_NEAR(m.reconstruction_rms(held_out, c.validation.projection_iterations, 1), best, 1e-9 * best);
}
}  // namespace

TEST(GpdmModel, EarlyStoppingReturnsTheBestHeldOutCheck) {
  const Split d = split_even_odd(make_synthetic(180, 140, 11));
  GpdmConfig c = small_config();
  c.lbfgs.max_iterations = 400;
  c.validation.interval = 5;
  c.validation.rule.patience = 3;
  GpdmTrainingReport r;
  const GpdmModel m = train_gpdm(d.train, d.lengths, c, {}, {}, &r, d.held_out);
  std::cout << "early stopping: " << r.iterations << " iterations, " << r.validation.size() << " checks, best "
            << r.best_validation_rms << " at " << r.best_validation_iteration << " (start "
            << r.validation.front().rms << "); " << r.stop_reason << "\n";
  for (const ValidationCheck& v : r.validation) std::cout << "  check " << v.iteration << ": " << v.rms << "\n";
  expect_best_check_returned(m, r, d.held_out, c);
  for (size_t i = 0; i + 1 < r.validation.size(); ++i) EXPECT_EQ(r.validation[i].iteration % 5, 0);
  EXPECT_LT(r.best_validation_rms, 0.05);  // below the training noise
  // Training on to the iteration cap without the held-out checks ends worse on the held-out poses.
  GpdmTrainingReport full_report;
  const GpdmModel full = train_gpdm(d.train, d.lengths, c, {}, {}, &full_report);
  const double full_rms = full.reconstruction_rms(d.held_out, c.validation.projection_iterations, 1);
  std::cout << "without early stopping: " << full_report.iterations << " iterations, held-out " << full_rms << "\n";
  EXPECT_TRUE(r.early_stopped);
  EXPECT_LT(r.best_validation_rms, 0.9 * full_rms);
  EXPECT_LT(r.iterations, c.lbfgs.max_iterations);
  // The patience rule, replayed: exactly `patience` checks after the last one that beat the bar.
  double bar_best = std::numeric_limits<double>::infinity();
  size_t last_beating = 0;
  for (size_t i = 0; i < r.validation.size(); ++i) {
    if (r.validation[i].rms < bar_best * (1 - c.validation.rule.min_improvement)) {
      bar_best = r.validation[i].rms;
      last_beating = i;
    } else {
      bar_best = std::min(bar_best, r.validation[i].rms);
    }
  }
  EXPECT_EQ(r.validation.size() - 1 - last_beating, static_cast<size_t>(c.validation.rule.patience));
}

TEST(GpdmModel, EarlyStoppingPatienceStopsTraining) {
  const Split d = split_even_odd(make_synthetic(90, 70, 12));
  GpdmConfig c = small_config();
  c.validation.interval = 4;
  c.validation.rule.patience = 2;
  c.validation.rule.min_improvement = 0.9;  // demands a 10x gain per check: only the first check can pass
  GpdmTrainingReport r;
  const GpdmModel m = train_gpdm(d.train, d.lengths, c, {}, {}, &r, d.held_out);
  EXPECT_TRUE(r.early_stopped);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.iterations, 8);  // checks at 0 (best), 4 and 8 (no 10x gain): two without improvement
  ASSERT_EQ(r.validation.size(), 3u);
  EXPECT_NE(r.stop_reason.find("held-out"), std::string::npos);
  expect_best_check_returned(m, r, d.held_out, c);

  // With W in closed form the checks compute W the same way the trained model does.
  GpdmConfig cp = c;
  cp.profile_scales = true;
  GpdmTrainingReport rp;
  const GpdmModel mp = train_gpdm(d.train, d.lengths, cp, {}, {}, &rp, d.held_out);
  EXPECT_TRUE(rp.early_stopped);
  expect_best_check_returned(mp, rp, d.held_out, cp);

  // The sparse model stops the same way and returns its best check too.
  c.inducing_points = 20;
  GpdmTrainingReport rs;
  const GpdmModel ms = train_gpdm(d.train, d.lengths, c, {}, {}, &rs, d.held_out);
  EXPECT_TRUE(rs.early_stopped);
  expect_best_check_returned(ms, rs, d.held_out, c);

  // Held-out poses of another width are refused.
  EXPECT_THROW(train_gpdm(d.train, d.lengths, c, {}, {}, &rs, d.held_out.leftCols(5)), std::invalid_argument);
}

// Whatever ends the run (here the caller's callback, at a check iteration and between two), the last point is
// checked and the best check is returned; the warm start stage is not checked.
TEST(GpdmModel, EarlyStoppingChecksTheLastPointWhenTheCallerStops) {
  const Split d = split_even_odd(make_synthetic(90, 70, 13));
  GpdmConfig c = small_config();
  c.validation.interval = 5;
  c.validation.rule.patience = 100;
  for (int stop_at : {10, 12}) {
    GpdmTrainingReport r;
    const GpdmModel m = train_gpdm(d.train, d.lengths, c, [&](const optim::IterationLog& l) {
      return l.iteration < stop_at;
    }, {}, &r, d.held_out);
    EXPECT_EQ(r.iterations, stop_at);
    EXPECT_FALSE(r.early_stopped);
    ASSERT_FALSE(r.validation.empty());
    EXPECT_EQ(r.validation.back().iteration, stop_at);
    EXPECT_EQ(r.validation.size(), stop_at == 10 ? 3u : 4u);  // 0, 5, 10 / 0, 5, 10, 12
    for (const optim::IterationLog& l : r.log) EXPECT_EQ(l.point, nullptr);
    expect_best_check_returned(m, r, d.held_out, c);
  }
  c.warm_start_stride = 3;
  c.lbfgs.max_iterations = 12;
  GpdmTrainingReport w;
  const GpdmModel mw = train_gpdm(d.train, d.lengths, c, {}, {}, &w, d.held_out);
  EXPECT_GT(w.warm_start_iterations, 0);
  EXPECT_EQ(w.validation.front().iteration, 0);  // the full-data stage's start, after the warm start
  EXPECT_EQ(w.validation.back().iteration, w.iterations);
  expect_best_check_returned(mw, w, d.held_out, c);
}

TEST(GpdmModel, RejectsBadInput) {
  const Synthetic s = make_synthetic(10, 10, 8);
  EXPECT_THROW(train_gpdm(s.noisy, {10, 9}, small_config()), std::invalid_argument);
  GpdmConfig c = small_config();
  c.latent_dim = 0;
  EXPECT_THROW(train_gpdm(s.noisy, s.lengths, c), std::invalid_argument);
  Eigen::MatrixXd bad = s.noisy;
  bad(3, 3) = std::nan("");
  EXPECT_THROW(train_gpdm(bad, s.lengths, small_config()), std::invalid_argument);
}
