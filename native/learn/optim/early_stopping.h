// SPDX-License-Identifier: GPL-3.0-or-later
// Early stopping on a held-out score, for any iterative trainer (the CRF's held-out log-likelihood, the
// GPDM's held-out reconstruction error). Lower scores are better.
//
// The trainer scores the current point now and then (every iteration, or every k) and calls record().
// The best-scoring point is kept, so the trainer returns it whatever ends the run. With the rule
// (patience P, minimum relative improvement r):
//   a score s counts as progress when s < best * (1 - r) (the first score always does);
//   the kept point moves whenever s < best, also by less than r (a small gain still counts as the answer);
//   the run stops after P scores in a row without progress.
// r = 0 is the plain rule "stop after P scores without a new best". A score that is not finite (the model at
// that point could not be built or scored) is never progress and never kept.
#pragma once

#include <cmath>
#include <stdexcept>

#include <Eigen/Core>

namespace coverbal::optim {

struct EarlyStoppingRule {
  int patience = 5;              // P: scores in a row without progress before stopping (>= 1)
  double min_improvement = 0.0;  // r: relative gain that counts as progress, in [0, 1)
  void check() const {
    if (patience < 1) throw std::invalid_argument("early stopping: patience must be >= 1");
    if (!(min_improvement >= 0 && min_improvement < 1))
      throw std::invalid_argument("early stopping: min_improvement must be in [0, 1)");
  }
};

class EarlyStopping {
 public:
  explicit EarlyStopping(EarlyStoppingRule rule) : rule_(rule) { rule_.check(); }

  // Records `score` of point x at `iteration` (objective: the training objective there, kept with the point).
  // Returns false once the rule says stop.
  bool record(int iteration, double score, const Eigen::VectorXd& x, double objective = 0.0) {
    last_iteration_ = iteration;
    const bool finite = std::isfinite(score);
    const bool first = !has_best();
    const bool progress = finite && (first || score < best_score_ * (1 - rule_.min_improvement));
    if (finite && (first || score < best_score_)) {
      best_x_ = x;
      best_score_ = score;
      best_objective_ = objective;
      best_iteration_ = iteration;
    }
    since_progress_ = progress ? 0 : since_progress_ + 1;
    stopped_ = since_progress_ >= rule_.patience;
    return !stopped_;
  }

  bool has_best() const { return best_iteration_ >= 0; }
  const Eigen::VectorXd& best_point() const { return best_x_; }  // empty before the first finite score
  double best_score() const { return best_score_; }
  double best_objective() const { return best_objective_; }
  int best_iteration() const { return best_iteration_; }          // -1 before the first finite score
  int last_iteration() const { return last_iteration_; }          // -1 before the first score
  bool stopped() const { return stopped_; }                       // the rule asked to stop
  const EarlyStoppingRule& rule() const { return rule_; }

 private:
  EarlyStoppingRule rule_;
  Eigen::VectorXd best_x_;
  double best_score_ = 0, best_objective_ = 0;
  int best_iteration_ = -1, last_iteration_ = -1, since_progress_ = 0;
  bool stopped_ = false;
};

}  // namespace coverbal::optim
