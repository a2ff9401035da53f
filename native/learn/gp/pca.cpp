// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/gp/pca.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>

namespace coverbal::gp {

PrincipalAxes principal_axes(const Eigen::MatrixXd& Y, Eigen::Index k, bool centred) {
  if (k < 0 || k > Y.cols()) throw std::invalid_argument("pca: the number of axes must be in [0, D]");
  PrincipalAxes out;
  out.mean = centred ? Eigen::RowVectorXd::Zero(Y.cols()) : Eigen::RowVectorXd(Y.colwise().mean());
  const Eigen::MatrixXd cov = centred ? Eigen::MatrixXd(Y.transpose() * Y) : [&] {
    const Eigen::MatrixXd C = Y.rowwise() - out.mean;
    return Eigen::MatrixXd(C.transpose() * C);
  }();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov / std::max<double>(1.0, static_cast<double>(Y.rows() - 1)));
  // eigenvalues ascending: the last k columns, largest first
  out.axes.resize(Y.cols(), k);
  out.variances.resize(k);
  for (Eigen::Index j = 0; j < k; ++j) {
    out.axes.col(j) = eig.eigenvectors().col(Y.cols() - 1 - j);
    out.variances[j] = eig.eigenvalues()[Y.cols() - 1 - j];
    Eigen::Index imax;
    out.axes.col(j).cwiseAbs().maxCoeff(&imax);
    if (out.axes(imax, j) < 0) out.axes.col(j) = -out.axes.col(j);  // deterministic sign
  }
  return out;
}

Eigen::MatrixXd pca_latent(const Eigen::MatrixXd& Yc, Eigen::Index q) {
  if (q > Yc.cols()) throw std::invalid_argument("gpdm: latent_dim must not exceed the pose dimension");
  const PrincipalAxes p = principal_axes(Yc, q, true);
  const double top = std::sqrt(std::max(1e-300, q > 0 ? p.variances[0] : 1.0));
  return (Yc * p.axes) / top;
}

}  // namespace coverbal::gp
