// SPDX-License-Identifier: GPL-3.0-or-later
// Limited-memory BFGS (Nocedal & Wright, Numerical Optimization, 2nd ed., Alg. 7.4 two-loop recursion)
// with a strong-Wolfe line search (Alg. 3.5/3.6, cubic interpolation in the zoom phase).
//
// Every stopping rule is explicit. The best point seen is kept, so a cancelled run (progress sink or the
// iteration callback returning false) or a failed line search still returns something usable.
#pragma once

#include <algorithm>
#include <functional>
#include <string>

#include <Eigen/Core>

#include "common/progress.h"
#include "learn/optim/objective.h"

namespace coverbal::optim {

struct LbfgsParams {
  int history = 10;               // m: (s, y) pairs kept
  int max_iterations = 200;       // hard cap on iterations
  int max_evaluations = 2000;     // hard cap on objective evaluations (line-search trials included);
                                  // 0 = max(10, 5 * max_iterations)
  double gradient_tolerance = 1e-5;  // stop when ||g||_inf <= tol * max(1, ||x||_inf)
  double relative_decrease = 1e-10;  // stop when (f_prev - f) <= tol * max(|f|, |f_prev|, 1) over `past` iterations
  int past = 3;
  int max_line_search = 30;       // trials per line search
  double wolfe_c1 = 1e-4;         // sufficient decrease
  double wolfe_c2 = 0.9;          // curvature (0.9 is the quasi-Newton choice)
  double max_step = 1e20;

  // Throws std::invalid_argument on nonsensical settings.
  void check() const;
  int evaluation_limit() const { return max_evaluations > 0 ? max_evaluations : std::max(10, 5 * max_iterations); }
};

// One line of the per-iteration training log.
struct IterationLog {
  int iteration = 0;        // 1-based
  double value = 0;         // f(x) after the step
  double gradient_norm = 0; // ||g||_2
  double step = 0;          // accepted step length along the search direction
  int evaluations = 0;      // objective evaluations so far
  double seconds = 0;       // wall time since the start
  const Eigen::VectorXd* point = nullptr;  // x after the step; valid only inside the callback
};

struct LbfgsResult {
  Eigen::VectorXd x;       // best point seen
  double value = 0;        // f at x
  int iterations = 0;
  int evaluations = 0;
  bool converged = false;  // stopped by a tolerance (not a cap, failure or cancel)
  bool cancelled = false;
  std::string stop_reason;
};

// Return false to stop after this iteration (early stopping); the best point so far is returned.
using IterationCallback = std::function<bool(const IterationLog&)>;

// Minimises `objective` from x0. Progress fractions are iteration / max_iterations; a sink returning false
// cancels (result.cancelled = true, best point returned).
LbfgsResult minimize_lbfgs(Objective& objective, const Eigen::VectorXd& x0, const LbfgsParams& params,
                           const IterationCallback& on_iteration = {}, const Progress& progress = {});

// Central finite-difference gradient, for tests: g_i = (f(x + h e_i) - f(x - h e_i)) / 2h, h = step*max(1,|x_i|).
Eigen::VectorXd finite_difference_gradient(Objective& objective, const Eigen::VectorXd& x, double step = 1e-6);

}  // namespace coverbal::optim
