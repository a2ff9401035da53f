// SPDX-License-Identifier: GPL-3.0-or-later
// coverbal manifold MODEL --plot manifold.png: the learned latent space, like the paper's Figure 3.
//
// The Q-D latent points are projected on their first two principal axes (learn/gp/pca.h); points are coloured
// by training label, thin lines join consecutive frames of each take, and arrows show the learned latent
// dynamics on a grid in that plane: at grid point g (other coordinates at the mean), the forward predictor's
// step from rest, f(g, g) - g, i.e. where the dynamics carries a pose that is not moving.
#include <ostream>
#include <sstream>

#include "cli/args.h"
#include "cli/command.h"
#include "cli/embedded_plots.h"
#include "cli/plot.h"
#include "common/atomic_file.h"
#include "learn/gp/pca.h"
#include "model/coverbal_model.h"

namespace coverbal::cli {
namespace {

int run(const Args& args, Io& io) {
  if (args.positionals().size() != 1) throw UsageError("expected one model file");
  if (!args.has("plot") && !args.has("csv")) throw UsageError("give --plot and/or --csv");
  const long long grid = args.get_int("grid", 15);
  if (grid < 2 || grid > 100) throw UsageError("--grid must be 2..100");
  const model::CoverbalModel m = model::CoverbalModel::load(args.positionals()[0]);
  const Eigen::MatrixXd& X = m.gpdm.X;  // [N][Q]
  const Eigen::Index Q = X.cols();
  const gp::PrincipalAxes pca = gp::principal_axes(X, std::min<Eigen::Index>(2, Q));
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(Q, 2);  // [Q][2] principal axes, largest variance first
  P.leftCols(pca.axes.cols()) = pca.axes;
  const Eigen::MatrixXd Z = (X.rowwise() - pca.mean) * P;  // [N][2]

  std::ostringstream pts;
  pts << "pc1,pc2,label,take\n";
  for (Eigen::Index i = 0; i < Z.rows(); ++i)
    pts << Z(i, 0) << ',' << Z(i, 1) << ',' << m.frame_labels[static_cast<size_t>(i)] << ','
        << m.frame_sequence[static_cast<size_t>(i)] << '\n';
  if (args.has("csv")) write_file_atomically(args.get("csv"), pts.str());

  if (args.has("plot")) {
    const Eigen::RowVector2d lo = Z.colwise().minCoeff(), hi = Z.colwise().maxCoeff();
    std::ostringstream arrows;
    arrows << "x,y,dx,dy\n";
    for (long a = 0; a < grid; ++a)
      for (long b = 0; b < grid; ++b) {
        const Eigen::Vector2d z(lo(0) + (hi(0) - lo(0)) * a / (grid - 1), lo(1) + (hi(1) - lo(1)) * b / (grid - 1));
        const Eigen::VectorXd g = pca.mean.transpose() + P * z;
        const Eigen::Vector2d step = P.transpose() * (m.forward.predict(g, g) - g);
        arrows << z(0) << ',' << z(1) << ',' << step(0) << ',' << step(1) << '\n';
      }
    std::string names;
    for (const auto& n : m.label_names) names += (names.empty() ? "" : "|") + n;
    std::ostringstream title;
    title << "GPDM latent space (" << X.rows() << " frames, Q = " << Q << "): first two principal axes";
    run_plot(kManifoldPlot, {{"points.csv", pts.str()}, {"arrows.csv", arrows.str()}},
             {args.get("plot"), title.str(), names}, args.get("plot"));
    io.out << "wrote " << args.get("plot") << "\n";
  }
  return kOk;
}

const CommandRegistration reg({
    "manifold",
    "plot a model's latent space (the paper's Figure 3)",
    "MODEL [--plot manifold.png] [--csv latent.csv]",
    "Draws the GPDM latent space: training frames coloured by label, lines in frame order, arrows for the\n"
    "learned dynamics (the forward predictor's step from rest, f(g, g) - g).",
    {
        {"plot", 0, true, false, "write the picture (PNG, PDF or SVG; drawn by matplotlib)", "manifold.png"},
        {"csv", 0, true, false, "write the projected points (pc1, pc2, label, take) as CSV", "latent.csv"},
        {"grid", 0, true, false, "arrows per axis of the dynamics field (default 15)", "N"},
    },
    &run,
});

}  // namespace
}  // namespace coverbal::cli
