// SPDX-License-Identifier: GPL-3.0-or-later
// GPDM objective: analytic gradients vs central finite differences per parameter block; the value vs a
// direct dense evaluation with Eigen (no LAPACK path); the kernel gradient helpers vs finite differences.
#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "learn/gp/gpdm_objective.h"
#include "learn/gp/kernels.h"
#include "learn/optim/lbfgs.h"
#include "portable_random.h"

using namespace coverbal;
using namespace coverbal::gp;

namespace {

double relative_error(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return (a - b).norm() / std::max(1e-8, b.norm());
}

Kernel map_kernel() {
  Kernel k;
  k.rbf_variance = 1.3;
  k.rbf_inverse_width = 0.7;
  k.has_bias = true;
  k.bias = 0.2;
  k.noise_precision = 20.0;
  return k;
}
Kernel dyn_kernel() {
  Kernel k;
  k.rbf_variance = 0.8;
  k.rbf_inverse_width = 1.5;
  k.has_linear = true;
  k.linear_variance = 0.3;
  k.noise_precision = 50.0;
  return k;
}

// -log N(T | 0, K) summed over the columns of T, by Eigen LLT.
double direct_gaussian_nll(const Eigen::MatrixXd& K, const Eigen::MatrixXd& T) {
  Eigen::LLT<Eigen::MatrixXd> llt(K);
  const double logdet = 2 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  const Eigen::MatrixXd S = llt.solve(T);
  const double n = static_cast<double>(K.rows()), c = static_cast<double>(T.cols());
  return 0.5 * c * logdet + 0.5 * T.cwiseProduct(S).sum() + 0.5 * n * c * std::log(2 * M_PI);
}

struct BlockCheck {
  const char* name;
  Eigen::Index offset, count;
};

void check_gradient_blocks(GpdmObjective& objective, const Eigen::VectorXd& theta, double tolerance) {
  Eigen::VectorXd grad(objective.dimension());
  objective.evaluate(theta, grad);
  const Eigen::VectorXd fd = optim::finite_difference_gradient(objective, theta, 1e-6);
  const auto& L = objective.layout();
  const BlockCheck blocks[] = {{"X", 0, L.n * L.q},
                               {"mapping hyperparameters", L.map_offset, L.map_count},
                               {"dynamics hyperparameters", L.dyn_offset, L.dyn_count},
                               {"scales W", L.w_offset, L.w_count}};
  for (const auto& b : blocks) {
    if (b.count == 0) continue;
    const double err = relative_error(grad.segment(b.offset, b.count), fd.segment(b.offset, b.count));
    EXPECT_LT(err, tolerance) << "block " << b.name << "\n analytic: " << grad.segment(b.offset, b.count).transpose()
                              << "\n numeric:  " << fd.segment(b.offset, b.count).transpose();
  }
}

}  // namespace

TEST(GpKernels, CrossGradientMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    Kernel k = dyn_kernel();
    k.has_bias = true;
    k.bias = 0.4;
    const Eigen::MatrixXd X1 = coverbal::testing::random_matrix(6, 3, rng), X2 = coverbal::testing::random_matrix(4, 3, rng);
    const Eigen::MatrixXd G = coverbal::testing::random_matrix(6, 4, rng);
    auto f = [&](const Kernel& kk, const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
      return cross_kernel(kk, a, b).cwiseProduct(G).sum();
    };
    Eigen::MatrixXd dX1 = Eigen::MatrixXd::Zero(6, 3), dX2 = Eigen::MatrixXd::Zero(4, 3);
    Eigen::VectorXd dlog = Eigen::VectorXd::Zero(kKernelParamCount);
    accumulate_cross_gradient(k, X1, X2, G, &dX1, &dX2, &dlog);
    const double h = 1e-6;
    for (Eigen::Index i = 0; i < X1.size(); ++i) {
      Eigen::MatrixXd a = X1, b = X1;
      a.data()[i] += h;
      b.data()[i] -= h;
      EXPECT_NEAR(dX1.data()[i], (f(k, a, X2) - f(k, b, X2)) / (2 * h), 1e-6 * std::max(1.0, std::abs(dX1.data()[i])));
    }
    for (Eigen::Index i = 0; i < X2.size(); ++i) {
      Eigen::MatrixXd a = X2, b = X2;
      a.data()[i] += h;
      b.data()[i] -= h;
      EXPECT_NEAR(dX2.data()[i], (f(k, X1, a) - f(k, X1, b)) / (2 * h), 1e-6 * std::max(1.0, std::abs(dX2.data()[i])));
    }
    for (int p = 0; p < 4; ++p) {  // noise does not enter the cross kernel
      const auto kp = static_cast<KernelParam>(p);
      Kernel a = k, b = k;
      a.set_value(kp, k.value(kp) * std::exp(h));
      b.set_value(kp, k.value(kp) * std::exp(-h));
      EXPECT_NEAR(dlog[p], (f(a, X1, X2) - f(b, X1, X2)) / (2 * h), 1e-6 * std::max(1.0, std::abs(dlog[p])))
          << Kernel::name(kp);
    }
  }
}

TEST(GpdmObjective, GradientMatchesFiniteDifferencesEveryBlock) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    const Eigen::Index n = 14, d = 5, q = 3;
    const std::vector<int> lengths = trial % 2 ? std::vector<int>{14} : std::vector<int>{8, 6};
    GpdmObjectiveOptions opt;
    opt.dynamics_weight = trial < 2 ? 1.0 : 2.5;  // GPDM and a balanced-style weight
    GpdmObjective objective(coverbal::testing::random_matrix(n, d, rng), lengths, q, map_kernel(), dyn_kernel(), opt);
    Eigen::VectorXd w = (coverbal::testing::random_matrix(d, 1, rng, 0.3).array().exp()).matrix();
    const Eigen::VectorXd theta = objective.pack(coverbal::testing::random_matrix(n, q, rng), map_kernel(), dyn_kernel(), w);
    check_gradient_blocks(objective, theta, 1e-4);
  }
}

TEST(GpdmObjective, GplvmGradientWithoutDynamics) {
  std::mt19937 rng(3);
  GpdmObjectiveOptions opt;
  opt.dynamics_weight = 0;
  GpdmObjective objective(coverbal::testing::random_matrix(10, 4, rng), {10}, 2, map_kernel(), dyn_kernel(), opt);
  EXPECT_EQ(objective.layout().dyn_count, 0);
  const Eigen::VectorXd theta = objective.pack(coverbal::testing::random_matrix(10, 2, rng), map_kernel(), dyn_kernel(),
                                               Eigen::VectorXd::Constant(4, 1.2));
  check_gradient_blocks(objective, theta, 1e-4);
}

// W profiled out: gradients of the remaining blocks vs finite differences of the profiled objective; its
// value equals the full objective at the closed-form W, where the full objective's W gradient vanishes.
TEST(GpdmObjective, ProfiledScalesGradientAndStationarity) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Index n = 15, d = 6, q = 3;
    const std::vector<int> lengths = trial == 1 ? std::vector<int>{15} : std::vector<int>{9, 6};
    GpdmObjectiveOptions opt;
    opt.dynamics_weight = trial == 2 ? 0.0 : 1.0;
    opt.profile_scales = true;
    const Eigen::MatrixXd Y = coverbal::testing::random_matrix(n, d, rng) * coverbal::testing::random_matrix(d, d, rng, 0.7);
    GpdmObjective profiled(Y, lengths, q, map_kernel(), dyn_kernel(), opt);
    EXPECT_EQ(profiled.layout().w_count, 0);
    const Eigen::MatrixXd X = coverbal::testing::random_matrix(n, q, rng);
    const Eigen::VectorXd theta = profiled.pack(X, map_kernel(), dyn_kernel(), Eigen::VectorXd::Ones(d));
    check_gradient_blocks(profiled, theta, 1e-4);

    Eigen::VectorXd g(profiled.dimension());
    const double value = profiled.evaluate(theta, g);
    const Eigen::VectorXd w = profiled.scales();
    opt.profile_scales = false;
    GpdmObjective full(Y, lengths, q, map_kernel(), dyn_kernel(), opt);
    Eigen::VectorXd gf(full.dimension());
    const double full_value = full.evaluate(full.pack(X, map_kernel(), dyn_kernel(), w), gf);
    EXPECT_NEAR(value, full_value, 1e-10 * std::abs(full_value));
    const auto& L = full.layout();
    EXPECT_LT(gf.segment(L.w_offset, L.w_count).cwiseAbs().maxCoeff(), 1e-8 * static_cast<double>(n));
    // any other W is worse
    const double worse = full.evaluate(full.pack(X, map_kernel(), dyn_kernel(), w * 1.1), gf);
    EXPECT_GT(worse, full_value);
  }
}

// The mapping term is invariant under X -> cX, beta_2 -> beta_2 / c^2 while the whole posterior falls as
// X shrinks (dynamics amplitudes and noise following c^2): the degeneracy fix_mapping_width removes. With
// it, the beta_2 gradient is 0 and every other entry is unchanged.
TEST(GpdmObjective, LatentScaleDegeneracyAndFixedMappingWidth) {
  std::mt19937 rng(23);
  const Eigen::Index n = 16, d = 5, q = 2;
  const Eigen::MatrixXd Y = coverbal::testing::random_matrix(n, d, rng), X = coverbal::testing::random_matrix(n, q, rng);
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(d);
  GpdmObjective free(Y, {16}, q, map_kernel(), dyn_kernel());
  Eigen::VectorXd g(free.dimension()), g2(free.dimension());
  free.evaluate(free.pack(X, map_kernel(), dyn_kernel(), w), g);
  const GpdmTerms t1 = free.last_terms();
  const double c = 0.5;
  Kernel mk = map_kernel(), dk = dyn_kernel();
  mk.rbf_inverse_width /= c * c;
  dk.rbf_variance *= c * c;
  dk.rbf_inverse_width /= c * c;
  dk.noise_precision /= c * c;
  const double shrunk = free.evaluate(free.pack(c * X, mk, dk, w), g2);
  EXPECT_NEAR(free.last_terms().mapping, t1.mapping, 1e-9 * std::abs(t1.mapping));
  EXPECT_LT(shrunk, t1.mapping + t1.dynamics + t1.first_frames + t1.priors - 10.0);

  GpdmObjectiveOptions opt;
  opt.fix_mapping_width = true;
  GpdmObjective fixed(Y, {16}, q, map_kernel(), dyn_kernel(), opt);
  Eigen::VectorXd gf(fixed.dimension());
  fixed.evaluate(fixed.pack(X, map_kernel(), dyn_kernel(), w), gf);
  const Eigen::Index width = fixed.layout().map_offset + 1;  // KernelParam order: variance, inverse width, ...
  EXPECT_EQ(gf[width], 0.0);
  EXPECT_NE(g[width], 0.0);
  gf[width] = g[width];
  EXPECT_LT((gf - g).cwiseAbs().maxCoeff(), 1e-12 * g.cwiseAbs().maxCoeff());
}

TEST(GpdmObjective, ValueMatchesDirectDenseEvaluation) {
  std::mt19937 rng(5);
  const Eigen::Index n = 20, d = 6, q = 3;
  const std::vector<int> lengths{12, 8};
  const Eigen::MatrixXd Y = coverbal::testing::random_matrix(n, d, rng), X = coverbal::testing::random_matrix(n, q, rng);
  const Eigen::VectorXd w = (coverbal::testing::random_matrix(d, 1, rng, 0.3).array().exp()).matrix();
  GpdmObjective objective(Y, lengths, q, map_kernel(), dyn_kernel());
  Eigen::VectorXd grad(objective.dimension());
  const double value = objective.evaluate(objective.pack(X, map_kernel(), dyn_kernel(), w), grad);

  // GPLVM likelihood: -log p(Y | X, beta, W) = sum_d -log N(w_d y_d | 0, K_Y) - N log|W|
  const Eigen::MatrixXd Ky = train_kernel(map_kernel(), X);
  const double mapping = direct_gaussian_nll(Ky, Y * w.asDiagonal()) - n * w.array().log().sum();
  EXPECT_NEAR(objective.last_terms().mapping, mapping, 1e-9 * std::abs(mapping));

  const DynamicsPairs pairs = make_dynamics_pairs(lengths, n);
  Eigen::MatrixXd Xin(pairs.in_index.size(), q), Xout(pairs.in_index.size(), q);
  for (size_t i = 0; i < pairs.in_index.size(); ++i) {
    Xin.row(static_cast<Eigen::Index>(i)) = X.row(pairs.in_index[i]);
    Xout.row(static_cast<Eigen::Index>(i)) = X.row(pairs.out_index[i]);
  }
  const double dynamics = direct_gaussian_nll(train_kernel(dyn_kernel(), Xin), Xout);
  EXPECT_NEAR(objective.last_terms().dynamics, dynamics, 1e-9 * std::abs(dynamics));

  double first = 0;
  for (auto f : pairs.first_index) first += 0.5 * X.row(f).squaredNorm() + 0.5 * q * std::log(2 * M_PI);
  double priors = std::log(1.3) + std::log(0.7) + std::log(20.0) + std::log(0.8) + std::log(1.5) + std::log(0.3) +
                  std::log(50.0) + w.squaredNorm() / (2e6);
  EXPECT_NEAR(value, mapping + dynamics + first + priors, 1e-9 * std::abs(value));
}

TEST(GpdmObjective, NotPositiveDefiniteReturnsInfinity) {
  std::mt19937 rng(2);
  Kernel k = map_kernel();
  GpdmObjective objective(coverbal::testing::random_matrix(6, 3, rng), {6}, 2, k, dyn_kernel());
  k.noise_precision = 1e300;  // no noise: coincident latent points make K_Y singular
  Eigen::MatrixXd X = Eigen::MatrixXd::Zero(6, 2);
  Eigen::VectorXd grad(objective.dimension());
  EXPECT_TRUE(std::isinf(objective.evaluate(objective.pack(X, k, dyn_kernel(), Eigen::VectorXd::Ones(3)), grad)));
}

TEST(GpdmObjective, RejectsBadSequenceLengths) {
  std::mt19937 rng(1);
  EXPECT_THROW(GpdmObjective(coverbal::testing::random_matrix(6, 3, rng), {3, 2}, 2, map_kernel(), dyn_kernel()), std::invalid_argument);
  EXPECT_THROW(GpdmObjective(coverbal::testing::random_matrix(6, 3, rng), {6, 0}, 2, map_kernel(), dyn_kernel()), std::invalid_argument);
}
