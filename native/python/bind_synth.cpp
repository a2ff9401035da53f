// SPDX-License-Identifier: GPL-3.0-or-later
// Gesture synthesis (synth/): segment selection, the paper's GP interpolation, latent resampling.
#include "learn/gp/latent_predictor.h"
#include "python/bindings.h"
#include "python/support.h"
#include "synth/latent_model.h"
#include "synth/pose_decoding.h"
#include "synth/resample.h"
#include "synth/segments.h"
#include "synth/synthesize.h"
#include "synth/transition.h"

namespace coverbal::python {

template <>
struct Fields<synth::SynthesisPiece> {
  static auto list() {
    using T = synth::SynthesisPiece;
    return std::make_tuple(field("run", &T::run), field("label", &T::label), field("output_start", &T::output_start),
                           field("output_length", &T::output_length), field("segment", &T::segment),
                           field("source_start", &T::source_start), field("source_length", &T::source_length),
                           field("dropped", &T::dropped), field("beat_offset", &T::beat_offset));
  }
};
template <>
struct Fields<synth::TransitionRecord> {
  static auto list() {
    using T = synth::TransitionRecord;
    return std::make_tuple(field("to_piece", &T::to_piece), field("output_start", &T::output_start),
                           field("length", &T::length), field("tries", &T::tries),
                           field("mean_square_step", &T::mean_square_step),
                           field("mean_square_disagreement", &T::mean_square_disagreement),
                           field("accepted", &T::accepted), field("held_start", &T::held_start));
  }
};
template <>
struct Fields<synth::SynthesisResult> {
  static auto list() {
    using T = synth::SynthesisResult;
    return std::make_tuple(field("latent", &T::latent), field("source", &T::source),
                           field("chosen_segments", &T::chosen_segments),
                           field("pieces", &T::pieces), field("transitions", &T::transitions),
                           field("transition_threshold", &T::transition_threshold));
  }
};
template <>
struct Fields<synth::TransitionPath> {
  static auto list() {
    using T = synth::TransitionPath;
    return std::make_tuple(field("path", &T::path), field("forward", &T::forward), field("backward", &T::backward),
                           field("mean_square_step", &T::mean_square_step),
                           field("mean_square_disagreement", &T::mean_square_disagreement));
  }
};
template <>
struct Fields<synth::LatentStepStatistics> {
  static auto list() {
    using T = synth::LatentStepStatistics;
    return std::make_tuple(field("count", &T::count), field("mean_square_step", &T::mean_square_step),
                           field("quantile_square_step", &T::quantile_square_step),
                           field("latent_variance", &T::latent_variance));
  }
};

namespace {

// A predictor argument: a LatentPredictor from a model (called directly, without the GIL), or any Python
// callable (a, b) -> [Q] (called with the GIL; a Python exception inside is rethrown to the caller).
class Predictor final : public synth::LatentPredictor {
 public:
  Predictor(const py::object& fn, const char* what) {
    if (py::isinstance<gp::SecondOrderPredictor>(fn)) {
      native_ = fn.cast<const gp::SecondOrderPredictor*>();
      keep_ = PyCallable(fn, what);  // holds the Python object (and so the predictor) alive
    } else {
      if (fn.is_none()) throw py::type_error(std::string(what) + " must be a LatentPredictor or a callable (a, b) -> [Q]");
      python_ = PyCallable(fn, what);
    }
  }
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override {
    if (native_) return native_->predict(a, b);
    return python_.locked([&](const py::object& f) { return f(a, b).cast<Eigen::VectorXd>(); });
  }

 private:
  const gp::SecondOrderPredictor* native_ = nullptr;
  PyCallable keep_, python_;
};

synth::SegmentTable segment_table_from(const Eigen::Ref<const RowMatrix>& latent,
                                       const Eigen::Ref<const IntRowMatrix>& segments) {
  if (segments.cols() != 4)
    throw py::value_error("segments must be [S][4] int rows (label, sequence, start, length), got " +
                          std::to_string(segments.cols()) + " columns");
  synth::SegmentTable table;
  table.latent = latent;
  for (Eigen::Index s = 0; s < segments.rows(); ++s)
    table.segments.push_back({segments(s, 0), segments(s, 1), segments(s, 2), segments(s, 3)});
  table.check();
  return table;
}

void bind_synth_settings(py::module_& m) {
  using synth::BeatWarpConfig;
  bind_settings<BeatWarpConfig>(m, "BeatWarpConfig", "Beat-level re-timing of synthesized pieces (synth/beat_warp.h)")
      .def_readwrite("max_rate_change", &BeatWarpConfig::max_rate_change, "rate bound r")
      .def_readwrite("resolution", &BeatWarpConfig::resolution, "grid points per frame")
      .def_readwrite("max_offset_frames", &BeatWarpConfig::max_offset_frames, "offset bound")
      .def_readwrite("rate_penalty", &BeatWarpConfig::rate_penalty, "cost of a rate change")
      .def_readwrite("lag_frames", &BeatWarpConfig::lag_frames, "motion follows speech by")
      .def_readwrite("speed_sd_floor", &BeatWarpConfig::speed_sd_floor)
      .def_readwrite("drive_sd_floor", &BeatWarpConfig::drive_sd_floor);
  using synth::SynthesisConfig;
  bind_settings<SynthesisConfig>(m, "SynthesisConfig", "Parameters of synthesize(); see docs/synthesis.md")
      .def_readwrite("seed", &SynthesisConfig::seed, "variations: same seed, same output")
      .def_readwrite("distance_weight", &SynthesisConfig::distance_weight, "selection: latent start-to-end distance")
      .def_readwrite("length_weight", &SynthesisConfig::length_weight, "selection: |ln(segment length / run length)|")
      .def_readwrite("repeat_penalty", &SynthesisConfig::repeat_penalty, "selection: cost of a recently used segment")
      .def_readwrite("repeat_window", &SynthesisConfig::repeat_window, "how many previous choices count as recent")
      .def_readwrite("variation", &SynthesisConfig::variation, "selection: weight of the seeded U[0,1) noise")
      .def_readwrite("max_time_warp", &SynthesisConfig::max_time_warp, "fraction a segment may be stretched/squeezed")
      .def_readwrite("min_chain_frames", &SynthesisConfig::min_chain_frames, "shortest chained remainder")
      .def_readwrite("transition_start_length", &SynthesisConfig::transition_start_length, "first M tried (>= 5)")
      .def_readwrite("transition_max_length", &SynthesisConfig::transition_max_length, "last M tried")
      .def_readwrite("transition_length_step", &SynthesisConfig::transition_length_step, "M increment per retry")
      .def_readwrite("transition_threshold", &SynthesisConfig::transition_threshold,
                     "accept MSD <= this; <= 0 derives it from the training latent steps")
      .def_readwrite("transition_threshold_quantile", &SynthesisConfig::transition_threshold_quantile,
                     "derived threshold = this quantile of training squared latent steps")
      .def_readwrite("beat_timing", &SynthesisConfig::beat_timing, "re-time pieces to the speech (synth/beat_warp.h)")
      .def_readwrite("beat", &SynthesisConfig::beat, "beat timing settings");
}

}  // namespace

void bind_synth(py::module_& m) {
  bind_synth_settings(m);
  m.def(
      "synthesize",
      [](const std::vector<int>& labels, const Eigen::Ref<const RowMatrix>& latent,
         const Eigen::Ref<const IntRowMatrix>& segments, const py::object& forward, const py::object& backward,
         const std::optional<synth::SynthesisConfig>& config, const py::object& progress,
         const py::kwargs& overrides) {
        const synth::SegmentTable table = segment_table_from(latent, segments);
        const Predictor f(forward, "forward"), g(backward, "backward");
        const synth::SynthesisConfig c = settings_with(config, overrides);
        const Progress p = make_progress(progress);
        synth::SynthesisResult r;
        {
          py::gil_scoped_release release;
          r = synth::synthesize(labels, table, f, g, c, p);
        }
        return as_dict(r);
      },
      py::arg("labels"), py::arg("latent"), py::arg("segments"), py::arg("forward"), py::arg("backward"),
      py::arg("config") = py::none(), py::arg("progress") = py::none(),
      "Latent path [T][Q] for a label track [T] (model frame rate), from training segments joined by the paper's\n"
      "GP interpolation (Chiu & Marsella 2014, 3.3). latent: training latent X [N][Q]; segments: int [S][4] rows\n"
      "(label, sequence, start row in X, length); forward / backward: a model's LatentPredictor, or callables\n"
      "forward(a=x[t-2], b=x[t-1]) and backward(a=x[t+2], b=x[t+1]) returning x[t] [Q]. config: SynthesisConfig;\n"
      "keywords override its fields. Returns dict(latent, chosen_segments (-1: dropped by the fallback), pieces,\n"
      "transitions, transition_threshold). Decode after resample_latent. See docs/synthesis.md.");
  m.def(
      "synth_transition",
      [](const Eigen::Ref<const RowMatrix>& ends, int length, const py::object& forward, const py::object& backward) {
        if (ends.rows() != 4) throw py::value_error("ends must be [4][Q]: path[0], path[1], path[M-2], path[M-1]");
        const synth::TransitionEnds e{ends.row(0).transpose(), ends.row(1).transpose(), ends.row(2).transpose(),
                                      ends.row(3).transpose()};
        const Predictor f(forward, "forward"), g(backward, "backward");
        synth::TransitionPath t;
        {
          py::gil_scoped_release release;
          t = synth::interpolate_transition(e, length, f, g);
        }
        return as_dict(t);
      },
      py::arg("ends"), py::arg("length"), py::arg("forward"), py::arg("backward"),
      "One transition of length M >= 4 between known points ends [4][Q]; dict(path [M][Q], forward, backward,\n"
      "mean_square_step, mean_square_disagreement).");
  m.def(
      "resample_latent",
      [](const Eigen::Ref<const RowMatrix>& latent, double fps_in, double fps_out, long frame_count) {
        const RowMatrix in = latent;
        const long n = frame_count >= 0 ? frame_count : synth::resampled_frame_count(in.rows(), fps_in, fps_out);
        Eigen::MatrixXd out;
        {
          py::gil_scoped_release release;
          out = synth::resample_latent(in, fps_in, fps_out, n);
        }
        return RowMatrix(out);
      },
      py::arg("latent"), py::arg("fps_in"), py::arg("fps_out"), py::arg("frame_count") = -1,
      "Catmull-Rom resampling of a latent path [T][Q] from fps_in to fps_out; frame_count < 0 means\n"
      "round(T * fps_out / fps_in). Output frame j is at time j / fps_out.");
  m.def(
      "join_generated_runs",
      [](const Eigen::Ref<const RowMatrix>& mean, const Eigen::Ref<const RowMatrix>& known_poses,
         const std::vector<bool>& known, double fps) {
        const Eigen::MatrixXd mu = mean, y = known_poses;
        Eigen::MatrixXd out;
        {
          py::gil_scoped_release release;
          out = synth::join_generated_runs(mu, y, known, fps);
        }
        return RowMatrix(out);
      },
      py::arg("mean"), py::arg("known_poses"), py::arg("known"), py::arg("fps"),
      "capture decoding's join step (synth/pose_decoding.h): known_poses [T][D] where known [T] is true, elsewhere\n"
      "mean [T][D] plus the correction that continues the known frames' position and velocity on both sides,\n"
      "blended with the cubic Hermite of the known poses by the span between them at the rows' rate fps (a model's\n"
      "fps as its capture decoding does; 0: no blend, the GP's shape throughout).");
  m.def(
      "build_segment_table",
      [](const std::vector<int>& frame_labels, const std::vector<int>& frame_sequence) {
        const synth::SegmentTable t =
            synth::build_segment_table(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(frame_labels.size()), 0),
                                       frame_labels, frame_sequence);
        return synth::segment_rows(t);
      },
      py::arg("frame_labels"), py::arg("frame_sequence"),
      "Segments [S][4] (label, sequence, start, length): the runs of equal labels inside each sequence.");
  m.def(
      "latent_step_statistics",
      [](const Eigen::Ref<const RowMatrix>& latent, const Eigen::Ref<const IntRowMatrix>& segments, double quantile) {
        return as_dict(synth::latent_step_statistics(segment_table_from(latent, segments), quantile));
      },
      py::arg("latent"), py::arg("segments"),
      py::arg("quantile") = synth::SynthesisConfig{}.transition_threshold_quantile,
      "Squared latent steps inside segments: dict(count, mean_square_step, quantile_square_step, latent_variance).");
}

}  // namespace coverbal::python
