// SPDX-License-Identifier: GPL-3.0-or-later
// The GPDM and the second-order latent predictors (learn/gp/).
#include <optional>

#include "learn/gp/gpdm.h"
#include "learn/gp/gpdm_train.h"
#include "learn/gp/latent_predictor.h"
#include "learn/gp/pca.h"
#include "python/bindings.h"
#include "python/support.h"

namespace coverbal::python {

template <>
struct Fields<optim::IterationLog> {
  static auto list() {
    using T = optim::IterationLog;
    return std::make_tuple(field("iteration", &T::iteration), field("value", &T::value),
                           field("gradient_norm", &T::gradient_norm), field("step", &T::step),
                           field("evaluations", &T::evaluations), field("seconds", &T::seconds));
  }
};
template <>
struct Fields<gp::ValidationCheck> {
  static auto list() {
    using T = gp::ValidationCheck;
    return std::make_tuple(field("iteration", &T::iteration), field("seconds", &T::seconds),
                           field("objective", &T::objective), field("rms", &T::rms));
  }
};
template <>
struct Fields<gp::GpdmTrainingReport> {
  static auto list() {
    using T = gp::GpdmTrainingReport;
    return std::make_tuple(
        field("iterations", &T::iterations), field("evaluations", &T::evaluations),
        field("initial_value", &T::initial_value), field("final_value", &T::final_value),
        field("seconds", &T::seconds), field("converged", &T::converged), field("cancelled", &T::cancelled),
        field("stop_reason", &T::stop_reason), field("buffer_bytes", &T::buffer_bytes),
        field("warm_start_frames", &T::warm_start_frames), field("warm_start_iterations", &T::warm_start_iterations),
        field("warm_start_evaluations", &T::warm_start_evaluations),
        field("warm_start_seconds", &T::warm_start_seconds), field("validation", &T::validation),
        field("best_validation_iteration", &T::best_validation_iteration),
        field("best_validation_rms", &T::best_validation_rms), field("early_stopped", &T::early_stopped),
        field("validation_seconds", &T::validation_seconds), field("log", &T::log));
  }
};
template <>
struct Fields<gp::StepStatistics> {
  static auto list() {
    using T = gp::StepStatistics;
    return std::make_tuple(field("mean", &T::mean), field("median", &T::median), field("p95", &T::p95),
                           field("max", &T::max), field("mean_acceleration_ratio", &T::mean_acceleration_ratio));
  }
};

namespace {

py::dict arrays_dict(const std::map<std::string, Eigen::MatrixXd>& a) {
  py::dict d;
  for (const auto& [k, v] : a) d[py::str(k)] = RowMatrix(v);
  return d;
}

std::map<std::string, Eigen::MatrixXd> arrays_from(const py::dict& d) {
  std::map<std::string, Eigen::MatrixXd> a;
  for (auto item : d) {
    auto arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(item.second);
    if (!arr) throw py::value_error("from_arrays: every value must be a numeric array");
    if (arr.ndim() > 2) throw py::value_error("from_arrays: arrays must be at most 2-D");
    const Eigen::Index rows = arr.ndim() == 2 ? arr.shape(0) : 1, cols = arr.ndim() == 2 ? arr.shape(1) : arr.size();
    a[item.first.cast<std::string>()] = Eigen::Map<const RowMatrix>(arr.data(), rows, cols);
  }
  return a;
}

void bind_gp_settings(py::module_& m) {
  using gp::GpdmValidation;
  bind_settings<GpdmValidation>(m, "GpdmValidation",
                                "GPDM held-out early stopping (learn/gp/gpdm_train.h): checked every `interval` "
                                "iterations by projecting the held-out poses")
      .def_readwrite("interval", &GpdmValidation::interval)
      .def_readwrite("rule", &GpdmValidation::rule)
      .def_readwrite("projection_iterations", &GpdmValidation::projection_iterations);
  using gp::GpdmConfig;
  bind_settings<GpdmConfig>(m, "GpdmConfig", "GPDM training settings (learn/gp/gpdm_train.h, docs/gpdm.md)")
      .def_readwrite("latent_dim", &GpdmConfig::latent_dim, "Q (the paper's 9)")
      .def_readwrite("dynamics_weight", &GpdmConfig::dynamics_weight, "lambda; 0 = GPLVM")
      .def_readwrite("balanced", &GpdmConfig::balanced, "balanced GPDM: lambda = D/Q")
      .def_readwrite("learn_scales", &GpdmConfig::learn_scales, "learn W")
      .def_readwrite("mapping_bias", &GpdmConfig::mapping_bias, "bias term in the mapping kernel")
      .def_readwrite("inducing_points", &GpdmConfig::inducing_points,
                     ("0 = dense; M > 0 = sparse (DTC); -1 = by size (dense up to " +
                      std::to_string(GpdmConfig::kDenseFrameLimit) + " frames, else " +
                      std::to_string(GpdmConfig::kSparseInducingPoints) + ")").c_str())
      .def_readwrite("lbfgs", &GpdmConfig::lbfgs)
      .def_readwrite("profile_scales", &GpdmConfig::profile_scales, "dense: W in closed form")
      .def_readwrite("warm_start_stride", &GpdmConfig::warm_start_stride, "dense: > 1 warm-starts on every k-th frame")
      .def_readwrite("warm_start_iterations", &GpdmConfig::warm_start_iterations, "warm start cap (0 = lbfgs's)")
      .def_readwrite("fix_latent_scale", &GpdmConfig::fix_latent_scale, "dense: mapping RBF width fixed at 1")
      .def_readwrite("mapping_snr", &GpdmConfig::mapping_snr, "dense: > 0 fixes the mapping's signal-to-noise ratio")
      .def_readwrite("fix_dynamics_kernel", &GpdmConfig::fix_dynamics_kernel, "dense: dynamics kernel kept at its start")
      .def_readwrite("blas_threads", &GpdmConfig::blas_threads, "OpenBLAS threads (0 = library default)")
      .def_readwrite("min_dimension_sd", &GpdmConfig::min_dimension_sd, "dimensions below this sd are not modelled")
      .def_readwrite("validation", &GpdmConfig::validation)
      .def("resolved_inducing_points", &GpdmConfig::resolved_inducing_points, py::arg("frames"),
           "Inducing points for N training frames (the size rule when inducing_points is -1; 0 = dense).");
  using gp::PredictorConfig;
  bind_settings<PredictorConfig>(m, "PredictorConfig", "Latent predictor training (learn/gp/latent_predictor.h)")
      .def_readwrite("max_training_pairs", &PredictorConfig::max_training_pairs, "evenly subsampled above this")
      .def_readwrite("max_iterations", &PredictorConfig::max_iterations, "L-BFGS on the hyperparameters");
}

}  // namespace

void bind_gp(py::module_& m) {
  bind_gp_settings(m);
  py::class_<gp::Kernel>(m, "GpKernel", "GP covariance: rbf + linear + bias + white noise (hyperparameter values)")
      .def_readonly("rbf_variance", &gp::Kernel::rbf_variance)
      .def_readonly("rbf_inverse_width", &gp::Kernel::rbf_inverse_width)
      .def_readonly("linear_variance", &gp::Kernel::linear_variance)
      .def_readonly("bias", &gp::Kernel::bias)
      .def_readonly("noise_precision", &gp::Kernel::noise_precision)
      .def_readonly("has_linear", &gp::Kernel::has_linear)
      .def_readonly("has_bias", &gp::Kernel::has_bias);
  py::class_<gp::GpdmModel>(m, "GpdmModel", "A trained GPDM: latent points, latent->pose GP mapping, dynamics")
      .def_property_readonly("X", [](const gp::GpdmModel& g) { return RowMatrix(g.X); }, "[N][Q] latent points")
      .def_property_readonly("mean", [](const gp::GpdmModel& g) { return Eigen::VectorXd(g.mean); })
      .def_property_readonly("scales", [](const gp::GpdmModel& g) { return Eigen::VectorXd(g.scales); })
      .def_property_readonly("fitted", [](const gp::GpdmModel& g) { return RowMatrix(g.fitted); },
                             "[N][D] reconstructions mean(X) of the training frames")
      .def_property_readonly("inducing", [](const gp::GpdmModel& g) { return RowMatrix(g.inducing); })
      .def_readonly("active_dims", &gp::GpdmModel::active_dims, "pose dimensions the GP models")
      .def_readonly("sequence_lengths", &gp::GpdmModel::sequence_lengths)
      .def_readonly("mapping", &gp::GpdmModel::mapping)
      .def_readonly("dynamics", &gp::GpdmModel::dynamics)
      .def_property_readonly("latent_dim", &gp::GpdmModel::latent_dim)
      .def_property_readonly("pose_dim", &gp::GpdmModel::pose_dim)
      .def("predict_mean", [](const gp::GpdmModel& g, const Eigen::MatrixXd& xs) {
        py::gil_scoped_release nogil;
        return RowMatrix(g.predict_mean(xs));
      }, py::arg("latent"), "GP mean poses [M][D] for latent points [M][Q].")
      .def("predict_variance", [](const gp::GpdmModel& g, const Eigen::MatrixXd& xs) {
        py::gil_scoped_release nogil;
        return RowMatrix(g.predict_variance(xs));
      }, py::arg("latent"), "Predictive variance [M][D] per pose dimension for latent points [M][Q].")
      .def("project", [](const gp::GpdmModel& g, const Eigen::VectorXd& y, int iters, bool use_variance) {
        py::gil_scoped_release nogil;
        return Eigen::VectorXd(g.project(y, iters, use_variance));
      }, py::arg("pose"), py::arg("max_iterations") = 100, py::arg("use_variance") = false,
         "Latent point [Q] of a pose [D], optimised from the nearest training reconstruction (least squares;\n"
         "use_variance: full -log p(y|x)). max_iterations 0 returns the nearest-neighbour start.")
      .def("project_all", [](const gp::GpdmModel& g, const Eigen::MatrixXd& ys, int iters, bool use_variance,
                             int threads) {
        py::gil_scoped_release nogil;
        return RowMatrix(g.project_all(ys, iters, use_variance, threads));
      }, py::arg("poses"), py::arg("max_iterations") = 100, py::arg("use_variance") = false, py::arg("threads") = 1,
         "Projects every row of poses [M][D] -> [M][Q] (rows split over `threads` threads).")
      .def("reconstruction_rms", [](const gp::GpdmModel& g, const Eigen::MatrixXd& ys, int iters, int threads) {
        py::gil_scoped_release nogil;
        return g.reconstruction_rms(ys, iters, threads);
      }, py::arg("poses"), py::arg("max_iterations") = 100, py::arg("threads") = 1,
         "RMS of poses [M][D] minus their reconstruction (projected, then the GP mean): the held-out error.")
      .def("arrays", [](const gp::GpdmModel& g) { return arrays_dict(g.arrays()); },
           "Named arrays (dict str -> 2-D float array) holding the whole model.")
      .def_static("from_arrays", [](const py::dict& d) { return gp::GpdmModel::from_arrays(arrays_from(d)); },
                  py::arg("arrays"), "Rebuilds a model from arrays().");
  m.def(
      "train_gpdm",
      [](const Eigen::MatrixXd& Y, const std::vector<int>& lengths, const std::optional<gp::GpdmConfig>& config,
         const std::optional<Eigen::MatrixXd>& validation_poses, const py::object& on_iteration,
         const py::object& progress, const py::kwargs& overrides) {
        const gp::GpdmConfig c = settings_with(config, overrides);
        const PyCallable fn(on_iteration, "on_iteration");
        optim::IterationCallback cb;
        if (fn)
          cb = [fn](const optim::IterationLog& l) {
            return fn.locked([&](const py::object& f) {
              const py::object r = f(as_dict(l));
              return r.is_none() ? true : r.cast<bool>();
            });
          };
        const Progress pr = make_progress(progress);
        gp::GpdmTrainingReport report;
        gp::GpdmModel model;
        {
          py::gil_scoped_release nogil;
          model = gp::train_gpdm(Y, lengths, c, cb, pr, &report, validation_poses ? *validation_poses : Eigen::MatrixXd());
        }
        return py::make_tuple(std::move(model), as_dict(report));
      },
      py::arg("Y"), py::arg("sequence_lengths"), py::arg("config") = py::none(), py::arg("validation_poses") = py::none(),
      py::arg("on_iteration") = py::none(), py::arg("progress") = py::none(),
      "Trains a GPDM on poses Y [N][D] made of consecutive sequences (lengths sum to N). config: GpdmConfig;\n"
      "keywords override its fields (latent_dim=, inducing_points=, lbfgs=LbfgsParams(...), validation=...).\n"
      "validation_poses [M][D] (frames not in Y) turn on held-out early stopping (GpdmValidation).\n"
      "on_iteration(dict) -> False stops early (with validation: the best check is returned);\n"
      "progress(fraction, stage) -> False cancels (the lowest-objective point so far is returned).\n"
      "Returns (GpdmModel, report dict with iterations, seconds, stop_reason, log, validation,\n"
      "best_validation_iteration, early_stopped, ...).");
  py::class_<gp::SecondOrderPredictor>(m, "LatentPredictor",
                                       "Second-order latent GP predictor: forward f(x_{t-2}, x_{t-1}) -> x_t or "
                                       "backward g(x_{t+2}, x_{t+1}) -> x_t")
      .def("predict", &gp::SecondOrderPredictor::predict, py::arg("a"), py::arg("b"))
      .def("__call__", &gp::SecondOrderPredictor::predict, py::arg("a"), py::arg("b"),
           "predict(a, b): usable wherever synthesize() takes a predictor callable")
      .def_property_readonly("backward", [](const gp::SecondOrderPredictor& p) {
        return p.direction == gp::PredictorDirection::kBackward;
      })
      .def_property_readonly("latent_dim", &gp::SecondOrderPredictor::latent_dim)
      .def("arrays", [](const gp::SecondOrderPredictor& p, const std::string& prefix) {
        return arrays_dict(p.arrays(prefix));
      }, py::arg("prefix"))
      .def_static("from_arrays", [](const py::dict& d, const std::string& prefix) {
        return gp::SecondOrderPredictor::from_arrays(arrays_from(d), prefix);
      }, py::arg("arrays"), py::arg("prefix"));
  m.def(
      "train_latent_predictor",
      [](const Eigen::MatrixXd& X, const std::vector<int>& lengths, bool backward,
         const std::optional<gp::PredictorConfig>& config,
         const py::object& progress, const py::kwargs& overrides) {
        const gp::PredictorConfig c = settings_with(config, overrides);
        const Progress pr = make_progress(progress);
        py::gil_scoped_release nogil;
        return gp::SecondOrderPredictor::train(
            X, lengths, backward ? gp::PredictorDirection::kBackward : gp::PredictorDirection::kForward, c, pr);
      },
      py::arg("X"), py::arg("sequence_lengths"), py::arg("backward") = false, py::arg("config") = py::none(),
      py::arg("progress") = py::none(),
      "Trains the forward (or backward) second-order latent predictor on latent paths X [N][Q].\n"
      "config: PredictorConfig; keywords override its fields (max_training_pairs=, max_iterations=).");
  m.def("latent_path_statistics", [](const Eigen::MatrixXd& X, const std::vector<int>& lengths) {
    return as_dict(gp::step_statistics(X, lengths));
  }, py::arg("X"), py::arg("sequence_lengths"),
        "Step lengths |x_t - x_{t-1}| inside sequences: dict(mean, median, p95, max, mean_acceleration_ratio).");
  m.def("principal_axes", [](const Eigen::MatrixXd& X, Eigen::Index k) {
    const gp::PrincipalAxes p = gp::principal_axes(X, k);
    return py::make_tuple(Eigen::VectorXd(p.mean.transpose()), RowMatrix(p.axes), Eigen::VectorXd(p.variances));
  }, py::arg("X"), py::arg("k"),
        "PCA of the rows of X [N][D]: (mean [D], axes [D][k] largest variance first, variances [k]).");
}

}  // namespace coverbal::python
