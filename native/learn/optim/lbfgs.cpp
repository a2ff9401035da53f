// SPDX-License-Identifier: GPL-3.0-or-later
#include "learn/optim/lbfgs.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>
#include <vector>

namespace coverbal::optim {

void LbfgsParams::check() const {
  if (history < 1) throw std::invalid_argument("lbfgs: history must be >= 1");
  if (max_iterations < 0) throw std::invalid_argument("lbfgs: max_iterations must be >= 0");
  if (max_evaluations < 0) throw std::invalid_argument("lbfgs: max_evaluations must be >= 0 (0: 5 per iteration)");
  if (!(gradient_tolerance >= 0)) throw std::invalid_argument("lbfgs: gradient_tolerance must be >= 0");
  if (!(relative_decrease >= 0)) throw std::invalid_argument("lbfgs: relative_decrease must be >= 0");
  if (past < 1) throw std::invalid_argument("lbfgs: past must be >= 1");
  if (max_line_search < 1) throw std::invalid_argument("lbfgs: max_line_search must be >= 1");
  if (!(wolfe_c1 > 0 && wolfe_c1 < wolfe_c2 && wolfe_c2 < 1))
    throw std::invalid_argument("lbfgs: need 0 < wolfe_c1 < wolfe_c2 < 1");
  if (!(max_step > 0)) throw std::invalid_argument("lbfgs: max_step must be > 0");
}

namespace {

using Clock = std::chrono::steady_clock;

// Minimiser of the cubic through (a, fa, ga) and (b, fb, gb), safeguarded into [lo, hi].
double cubic_minimizer(double a, double fa, double ga, double b, double fb, double gb, double lo, double hi) {
  const double d1 = ga + gb - 3 * (fa - fb) / (a - b);
  const double disc = d1 * d1 - ga * gb;
  double t;
  if (disc >= 0 && std::isfinite(disc)) {
    const double d2 = std::copysign(std::sqrt(disc), b - a);
    t = b - (b - a) * (gb + d2 - d1) / (gb - ga + 2 * d2);
  } else {
    t = 0.5 * (a + b);
  }
  if (!std::isfinite(t)) t = 0.5 * (a + b);
  const double margin = 0.1 * (hi - lo);
  return std::clamp(t, lo + margin, hi - margin);
}

// State shared by the line search: evaluations along x + alpha d.
struct LineProbe {
  Objective& objective;
  const Eigen::VectorXd& x0;
  const Eigen::VectorXd& direction;
  Eigen::VectorXd x;     // last probed point
  Eigen::VectorXd grad;  // gradient there
  int evaluations = 0;

  double phi(double alpha, double& dphi) {
    x = x0 + alpha * direction;
    const double f = objective.evaluate(x, grad);
    ++evaluations;
    dphi = grad.dot(direction);
    if (!std::isfinite(f) || !std::isfinite(dphi)) {
      dphi = std::numeric_limits<double>::quiet_NaN();
      return std::numeric_limits<double>::infinity();
    }
    return f;
  }
};

struct LineResult {
  bool ok = false;
  double alpha = 0;
  double value = 0;
};

// Zoom phase (Nocedal & Wright Alg. 3.6) on a bracket [lo, hi] (either order) where lo satisfies
// sufficient decrease and has the lower value. If the curvature condition cannot be met within the trial
// budget, the best sufficient-decrease point found (lo) is accepted when it improves on f0.
LineResult zoom(LineProbe& probe, double f0, double g0, double lo, double flo, double glo, double hi, double fhi,
                double ghi, int trials_left, const LbfgsParams& p) {
  for (int z = 0; z < trials_left; ++z) {
    const double a = cubic_minimizer(lo, flo, glo, hi, fhi, ghi, std::min(lo, hi), std::max(lo, hi));
    double ga;
    const double fa = probe.phi(a, ga);
    if (!std::isfinite(fa) || fa > f0 + p.wolfe_c1 * a * g0 || fa >= flo) {
      hi = a;
      fhi = std::isfinite(fa) ? fa : std::numeric_limits<double>::max();
      ghi = std::isfinite(ga) ? ga : 0;
    } else {
      if (std::abs(ga) <= -p.wolfe_c2 * g0) return {true, a, fa};
      if (ga * (hi - lo) >= 0) {
        hi = lo;
        fhi = flo;
        ghi = glo;
      }
      lo = a;
      flo = fa;
      glo = ga;
    }
    if (std::abs(hi - lo) < 1e-16 * std::max(1.0, std::abs(lo))) break;
  }
  if (lo > 0 && flo < f0) {
    double gl;
    const double fl = probe.phi(lo, gl);  // leave probe.x/grad at the accepted point
    return {true, lo, fl};
  }
  return {};
}

// Strong-Wolfe line search (Nocedal & Wright Alg. 3.5). On success probe.x/grad hold the accepted point.
// Non-finite trial values shrink the step (a domain guard for GP objectives).
LineResult strong_wolfe(LineProbe& probe, double f0, double g0, double alpha1, const LbfgsParams& p) {
  double a_prev = 0, f_prev = f0, g_prev = g0;
  double alpha = alpha1;
  for (int trial = 0; trial < p.max_line_search; ++trial) {
    double g;
    const double f = probe.phi(alpha, g);
    if (!std::isfinite(f)) {  // out of domain: back off towards the last good point
      alpha = a_prev + 0.1 * (alpha - a_prev);
      continue;
    }
    const int left = p.max_line_search - trial;
    if (f > f0 + p.wolfe_c1 * alpha * g0 || (trial > 0 && f >= f_prev))
      return zoom(probe, f0, g0, a_prev, f_prev, g_prev, alpha, f, g, left, p);
    if (std::abs(g) <= -p.wolfe_c2 * g0) return {true, alpha, f};
    if (g >= 0) return zoom(probe, f0, g0, alpha, f, g, a_prev, f_prev, g_prev, left, p);
    a_prev = alpha;
    f_prev = f;
    g_prev = g;
    alpha = std::min(2.0 * alpha, p.max_step);
  }
  return {};
}

}  // namespace

LbfgsResult minimize_lbfgs(Objective& objective, const Eigen::VectorXd& x0, const LbfgsParams& params,
                           const IterationCallback& on_iteration, const Progress& progress) {
  params.check();
  const Eigen::Index n = objective.dimension();
  if (x0.size() != n) throw std::invalid_argument("lbfgs: x0 has the wrong size");
  const auto start = Clock::now();

  LbfgsResult result;
  Eigen::VectorXd x = x0, g(n), d(n);
  result.x = x0;
  double f;
  try {
    f = objective.evaluate(x, g);
  } catch (const Cancelled&) {
    result.cancelled = true;
    result.value = std::numeric_limits<double>::infinity();
    result.stop_reason = "cancelled";
    return result;
  }
  result.evaluations = 1;
  result.value = f;
  if (!std::isfinite(f)) throw std::invalid_argument("lbfgs: objective is not finite at the starting point");

  // (s, y) history as columns of preallocated ring buffers: S, Y: [n][m]
  const int m = params.history;
  Eigen::MatrixXd S(n, m), Y(n, m);
  std::vector<double> rho(static_cast<size_t>(m)), alpha(static_cast<size_t>(m));
  int stored = 0, head = 0;
  std::deque<double> recent{f};

  auto converged_by_gradient = [&](const Eigen::VectorXd& gx, const Eigen::VectorXd& xx) {
    return gx.lpNorm<Eigen::Infinity>() <= params.gradient_tolerance * std::max(1.0, xx.lpNorm<Eigen::Infinity>());
  };
  if (converged_by_gradient(g, x)) {
    result.converged = true;
    result.stop_reason = "gradient below tolerance at start";
    return result;
  }

  Eigen::VectorXd x_prev(n), g_prev(n);
  for (int iter = 1; iter <= params.max_iterations; ++iter) {
    // Two-loop recursion: d = -H g
    d = -g;
    for (int k = 0; k < stored; ++k) {
      const int j = (head - 1 - k + m) % m;
      alpha[j] = rho[j] * S.col(j).dot(d);
      d.noalias() -= alpha[j] * Y.col(j);
    }
    if (stored > 0) {
      const int j = (head - 1 + m) % m;
      d *= S.col(j).dot(Y.col(j)) / Y.col(j).squaredNorm();
    }
    for (int k = stored - 1; k >= 0; --k) {
      const int j = (head - 1 - k + m) % m;
      const double beta = rho[j] * Y.col(j).dot(d);
      d.noalias() += (alpha[j] - beta) * S.col(j);
    }
    double g0 = g.dot(d);
    if (!(g0 < 0)) {  // not a descent direction: restart from steepest descent
      d = -g;
      g0 = -g.squaredNorm();
      stored = 0;
    }
    const double alpha1 = (iter == 1 && stored == 0) ? std::min(1.0, 1.0 / std::sqrt(-g0)) : 1.0;

    x_prev = x;
    g_prev = g;
    LineProbe probe{objective, x_prev, d, Eigen::VectorXd(n), Eigen::VectorXd(n)};
    LineResult ls;
    try {
      ls = strong_wolfe(probe, f, g0, alpha1, params);
    } catch (const Cancelled&) {
      result.evaluations += probe.evaluations;
      result.cancelled = true;
      result.stop_reason = "cancelled";
      return result;
    }
    result.evaluations += probe.evaluations;
    if (!ls.ok) {
      result.stop_reason = "line search failed (at a minimum to machine precision, or a bad gradient)";
      result.converged = stored > 0 && converged_by_gradient(g, x);
      return result;
    }
    x = probe.x;
    g = probe.grad;
    f = ls.value;
    result.iterations = iter;
    if (f < result.value) {
      result.value = f;
      result.x = x;
    }

    // history update (skip pairs that would break positive definiteness)
    const double sy = (x - x_prev).dot(g - g_prev);
    if (sy > 1e-12 * (g - g_prev).squaredNorm()) {
      S.col(head) = x - x_prev;
      Y.col(head) = g - g_prev;
      rho[head] = 1.0 / sy;
      head = (head + 1) % m;
      stored = std::min(stored + 1, m);
    }

    IterationLog log;
    log.iteration = iter;
    log.value = f;
    log.gradient_norm = g.norm();
    log.step = ls.alpha;
    log.evaluations = result.evaluations;
    log.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    log.point = &x;
    bool keep_going = true;
    if (on_iteration) keep_going = on_iteration(log);
    try {
      progress.update(static_cast<double>(iter) / std::max(1, params.max_iterations), "optimising");
    } catch (const Cancelled&) {
      result.cancelled = true;
      result.stop_reason = "cancelled";
      return result;
    }
    if (!keep_going) {
      result.stop_reason = "stopped by callback (early stopping)";
      return result;
    }
    if (converged_by_gradient(g, x)) {
      result.converged = true;
      result.stop_reason = "gradient below tolerance";
      return result;
    }
    recent.push_back(f);
    if (static_cast<int>(recent.size()) > params.past + 1) recent.pop_front();
    if (static_cast<int>(recent.size()) == params.past + 1) {
      const double fp = recent.front();
      if (fp - f <= params.relative_decrease * std::max({std::abs(f), std::abs(fp), 1.0})) {
        result.converged = true;
        result.stop_reason = "relative decrease below tolerance";
        return result;
      }
    }
    if (result.evaluations >= params.evaluation_limit()) {
      result.stop_reason = "evaluation limit reached";
      return result;
    }
  }
  result.stop_reason = "iteration limit reached";
  return result;
}

Eigen::VectorXd finite_difference_gradient(Objective& objective, const Eigen::VectorXd& x, double step) {
  Eigen::VectorXd g(x.size()), scratch(x.size()), xp = x;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double h = step * std::max(1.0, std::abs(x[i]));
    xp[i] = x[i] + h;
    const double fp = objective.evaluate(xp, scratch);
    xp[i] = x[i] - h;
    const double fm = objective.evaluate(xp, scratch);
    xp[i] = x[i];
    g[i] = (fp - fm) / (2 * h);
  }
  return g;
}

}  // namespace coverbal::optim
