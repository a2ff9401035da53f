// SPDX-License-Identifier: GPL-3.0-or-later
// Principal component analysis of the rows of a matrix: the GPDM's starting latent points, and the plane the
// manifold plot (coverbal manifold) projects the latent space on.
#pragma once

#include <Eigen/Core>

namespace coverbal::gp {

struct PrincipalAxes {
  Eigen::RowVectorXd mean;    // [D] mean row (zero when the input was given as centred)
  Eigen::MatrixXd axes;       // [D][k] unit axes, largest variance first; sign: largest-magnitude loading > 0
  Eigen::VectorXd variances;  // [k] variance along each axis (divisor N - 1)
};

// The first k principal axes of the rows of Y [N][D] (k <= D). centred: Y is already centred (mean not taken).
PrincipalAxes principal_axes(const Eigen::MatrixXd& Y, Eigen::Index k, bool centred = false);

// First q principal-component scores of the centred Y [N][D], scaled so column 0 has unit variance. [N][q]
Eigen::MatrixXd pca_latent(const Eigen::MatrixXd& Y_centred, Eigen::Index q);

}  // namespace coverbal::gp
