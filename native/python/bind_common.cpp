// SPDX-License-Identifier: GPL-3.0-or-later
// Errors, and the optimiser settings every trainer embeds.
#include "common/error.h"
#include "common/progress.h"
#include "learn/optim/early_stopping.h"
#include "learn/optim/lbfgs.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

void bind_common(py::module_& m) {
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<Cancelled>(m, "Cancelled", PyExc_KeyboardInterrupt);

  using optim::LbfgsParams;
  bind_settings<LbfgsParams>(m, "LbfgsParams", "L-BFGS settings (learn/optim/lbfgs.h); every stopping rule explicit")
      .def_readwrite("history", &LbfgsParams::history, "(s, y) pairs kept")
      .def_readwrite("max_iterations", &LbfgsParams::max_iterations, "hard cap on iterations")
      .def_readwrite("max_evaluations", &LbfgsParams::max_evaluations,
                     "hard cap on objective evaluations (line-search trials included); 0 = max(10, 5 x max_iterations)")
      .def_readwrite("gradient_tolerance", &LbfgsParams::gradient_tolerance,
                     "stop when ||g||_inf <= tol * max(1, ||x||_inf)")
      .def_readwrite("relative_decrease", &LbfgsParams::relative_decrease,
                     "stop when f fell less than this * max(|f|, 1) over `past` iterations")
      .def_readwrite("past", &LbfgsParams::past, "iterations in the relative-decrease window")
      .def_readwrite("max_line_search", &LbfgsParams::max_line_search, "trials per line search")
      .def_readwrite("wolfe_c1", &LbfgsParams::wolfe_c1, "sufficient decrease constant")
      .def_readwrite("wolfe_c2", &LbfgsParams::wolfe_c2, "curvature constant")
      .def_readwrite("max_step", &LbfgsParams::max_step, "longest step tried");

  using optim::EarlyStoppingRule;
  bind_settings<EarlyStoppingRule>(m, "EarlyStoppingRule",
                                   "Held-out early stopping (learn/optim/early_stopping.h): stop after `patience` "
                                   "scores without a relative gain of `min_improvement`; the best point is returned")
      .def_readwrite("patience", &EarlyStoppingRule::patience)
      .def_readwrite("min_improvement", &EarlyStoppingRule::min_improvement);
}

}  // namespace coverbal::python
