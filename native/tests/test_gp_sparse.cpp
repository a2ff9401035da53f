// SPDX-License-Identifier: GPL-3.0-or-later
// Sparse (DTC) GPDM objective: gradients vs finite differences per block; the DTC term vs a direct dense
// evaluation of -log N(T | 0, K_nm K_mm^-1 K_mn + s2 I); with the inducing points at the training inputs
// it equals the exact GP term.
#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "learn/gp/gpdm_objective.h"
#include "learn/gp/sparse_gpdm_objective.h"
#include "learn/optim/lbfgs.h"
#include "portable_random.h"

using namespace coverbal;
using namespace coverbal::gp;

namespace {

Kernel map_kernel() {
  Kernel k;
  k.rbf_variance = 1.1;
  k.rbf_inverse_width = 0.6;
  k.has_bias = true;
  k.bias = 0.3;
  k.noise_precision = 10.0;
  return k;
}
Kernel dyn_kernel() {
  Kernel k;
  k.rbf_variance = 0.7;
  k.rbf_inverse_width = 1.2;
  k.has_linear = true;
  k.linear_variance = 0.4;
  k.noise_precision = 30.0;
  return k;
}

double gaussian_nll(const Eigen::MatrixXd& C, const Eigen::MatrixXd& T) {
  Eigen::LLT<Eigen::MatrixXd> llt(C);
  const double logdet = 2 * llt.matrixLLT().diagonal().array().log().sum();
  return 0.5 * T.cols() * logdet + 0.5 * T.cwiseProduct(llt.solve(T)).sum() +
         0.5 * C.rows() * T.cols() * std::log(2 * M_PI);
}

}  // namespace

TEST(SparseGpdm, DtcTermMatchesDirectEvaluation) {
  std::mt19937 rng(21);
  const Eigen::MatrixXd X = coverbal::testing::random_matrix(15, 2, rng), T = coverbal::testing::random_matrix(15, 3, rng), Z = coverbal::testing::random_matrix(5, 2, rng);
  const Kernel k = map_kernel();
  Eigen::MatrixXd dX, dT, dZ = Eigen::MatrixXd::Zero(5, 2);
  Eigen::VectorXd dlog;
  const double f = dtc_gp_term(k, X, T, Z, 1.0, dX, dT, dZ, dlog);
  Eigen::MatrixXd Kmm = cross_kernel(k, Z, Z);
  Kmm.diagonal().array() += 1e-6;
  const Eigen::MatrixXd Knm = cross_kernel(k, X, Z);
  Eigen::MatrixXd C = Knm * Kmm.llt().solve(Knm.transpose());
  C.diagonal().array() += 1.0 / k.noise_precision;
  EXPECT_NEAR(f, gaussian_nll(C, T), 1e-8 * std::abs(f));
}

TEST(SparseGpdm, InducingAtTrainingInputsEqualsExactGp) {
  std::mt19937 rng(22);
  const Eigen::MatrixXd X = coverbal::testing::random_matrix(12, 2, rng), T = coverbal::testing::random_matrix(12, 3, rng);
  const Kernel k = map_kernel();
  Eigen::MatrixXd dX, dT, dZ = Eigen::MatrixXd::Zero(12, 2);
  Eigen::VectorXd dlog;
  const double f = dtc_gp_term(k, X, T, X, 1.0, dX, dT, dZ, dlog);
  EXPECT_NEAR(f, gaussian_nll(train_kernel(k, X), T), 1e-4 * std::abs(f));  // up to the 1e-6 jitter
}

TEST(SparseGpdm, GradientMatchesFiniteDifferencesEveryBlock) {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Index n = 16, d = 4, q = 2, m = 5;
    GpdmObjectiveOptions opt;
    opt.dynamics_weight = trial == 2 ? 2.0 : 1.0;
    SparseGpdmObjective objective(coverbal::testing::random_matrix(n, d, rng), {9, 7}, q, m, map_kernel(), dyn_kernel(), opt);
    const Eigen::VectorXd w = (coverbal::testing::random_matrix(d, 1, rng, 0.3).array().exp()).matrix();
    const Eigen::VectorXd theta = objective.pack(coverbal::testing::random_matrix(n, q, rng), coverbal::testing::random_matrix(m, q, rng),
                                                 coverbal::testing::random_matrix(m, q, rng), map_kernel(), dyn_kernel(), w);
    Eigen::VectorXd grad(objective.dimension());
    objective.evaluate(theta, grad);
    const Eigen::VectorXd fd = optim::finite_difference_gradient(objective, theta, 1e-6);
    const auto& L = objective.layout();
    struct Block {
      const char* name;
      Eigen::Index offset, count;
    } blocks[] = {{"X", 0, n * q},
                  {"Z map", L.zmap_offset, m * q},
                  {"Z dyn", L.zdyn_offset, L.zdyn_count},
                  {"map hyper", L.map_offset, L.map_count},
                  {"dyn hyper", L.dyn_offset, L.dyn_count},
                  {"W", L.w_offset, L.w_count}};
    for (const auto& b : blocks) {
      ASSERT_GT(b.count, 0);
      const Eigen::VectorXd a = grad.segment(b.offset, b.count), nu = fd.segment(b.offset, b.count);
      EXPECT_LT((a - nu).norm() / std::max(1e-8, nu.norm()), 1e-4)
          << b.name << "\n analytic " << a.transpose() << "\n numeric  " << nu.transpose();
    }
  }
}

TEST(SparseGpdm, FullObjectiveWithAllInducingPointsMatchesDense) {
  std::mt19937 rng(24);
  const Eigen::Index n = 10, d = 3, q = 2;
  const Eigen::MatrixXd Y = coverbal::testing::random_matrix(n, d, rng), X = coverbal::testing::random_matrix(n, q, rng);
  const std::vector<int> lengths{6, 4};
  GpdmObjective dense(Y, lengths, q, map_kernel(), dyn_kernel());
  SparseGpdmObjective sparse(Y, lengths, q, n, map_kernel(), dyn_kernel());
  // Mapping inducing points = X makes the DTC mapping term exact. (The dynamics GP has N - S = 8 inputs but
  // M = 10 inducing points here, so its term is not comparable; only mapping, priors and first frames are.)
  const Eigen::VectorXd w = Eigen::VectorXd::Constant(d, 0.8);
  Eigen::VectorXd g1(dense.dimension()), g2(sparse.dimension());
  dense.evaluate(dense.pack(X, map_kernel(), dyn_kernel(), w), g1);
  sparse.evaluate(sparse.pack(X, X, X, map_kernel(), dyn_kernel(), w), g2);
  EXPECT_NEAR(dense.last_terms().mapping, sparse.last_terms().mapping, 1e-4 * std::abs(dense.last_terms().mapping));
  EXPECT_NEAR(dense.last_terms().priors, sparse.last_terms().priors, 1e-12);
  EXPECT_NEAR(dense.last_terms().first_frames, sparse.last_terms().first_frames, 1e-12);
}
