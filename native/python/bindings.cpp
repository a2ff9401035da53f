// SPDX-License-Identifier: GPL-3.0-or-later
// _coverbal: the one pybind11 file. Thin: convert arrays, release the GIL around heavy work, map errors.
// Each concern has its own bind_* function below; docstrings are written here once.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <optional>

#include "audio/features.h"
#include "common/error.h"
#include "common/progress.h"
#include "crf/model.h"
#include "crf/serialize.h"
#include "crf/train.h"
#include "learn/gp/gpdm.h"
#include "model/coverbal_model.h"
#include "learn/gp/latent_predictor.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/pose_vector.h"
#include "synth/resample.h"
#include "synth/segments.h"
#include "synth/synthesize.h"
#include "synth/transition.h"

namespace py = pybind11;
using namespace coverbal;

namespace {

// Wraps a Python callable(fraction, stage) -> bool|None as a Progress; re-acquires the GIL to call it.
Progress make_progress(const py::object& callback) {
  if (callback.is_none()) return Progress();
  // The callable is released with the GIL held, whichever thread drops the last copy.
  auto holder = std::shared_ptr<py::object>(new py::object(callback), [](py::object* o) {
    py::gil_scoped_acquire gil;
    delete o;
  });
  return Progress([holder](double f, const std::string& s) {
    py::gil_scoped_acquire gil;
    py::object r = (*holder)(f, s);
    return r.is_none() ? true : r.cast<bool>();
  });
}

// ---- motion ---------------------------------------------------------------------------------------------
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

py::array_t<double> positions_array(const motion::WorldPose& w) {
  py::array_t<double> out({w.frames, w.joints, 3});
  auto r = out.mutable_unchecked<3>();
  for (int f = 0; f < w.frames; ++f)
    for (int j = 0; j < w.joints; ++j)
      for (int a = 0; a < 3; ++a) r(f, j, a) = w.position(f, j)[a];
  return out;
}

py::array_t<double> quaternion_array(const std::vector<Eigen::Quaterniond>& q, int frames, int joints) {
  py::array_t<double> out({frames, joints, 4});  // (w, x, y, z), Blender's order
  auto r = out.mutable_unchecked<3>();
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const auto& v = q[static_cast<size_t>(f * joints + j)];
      r(f, j, 0) = v.w();
      r(f, j, 1) = v.x();
      r(f, j, 2) = v.y();
      r(f, j, 3) = v.z();
    }
  return out;
}

py::dict annotation_dict(const motion::Annotation& a, const motion::Skeleton& sk) {
  py::dict d;
  d["labels"] = py::array_t<int>(static_cast<py::ssize_t>(a.labels.size()), a.labels.data());
  d["lift"] = a.lift;
  py::list segs;
  for (const auto& s : a.segments) segs.append(py::make_tuple(s.label, s.start, s.length));
  d["segments"] = segs;
  d["wrist_speed"] = a.wrist_speed;
  d["left_wrist"] = a.left.wrist >= 0 ? py::cast(sk.joints[static_cast<size_t>(a.left.wrist)].name) : py::none();
  d["right_wrist"] = a.right.wrist >= 0 ? py::cast(sk.joints[static_cast<size_t>(a.right.wrist)].name) : py::none();
  return d;
}

motion::AnnotationConfig annotation_config(double threshold, const std::string& left, const std::string& right,
                                           const std::string& scheme = "wrist-height") {
  motion::AnnotationConfig c;
  c.scheme = motion::parse_annotation_scheme(scheme);
  c.threshold = threshold;
  c.left_wrist = left;
  c.right_wrist = right;
  return c;
}

void bind_motion(py::module_& m) {
  py::class_<motion::Motion>(m, "Motion", "Skeleton + channel data of a BVH take (channels in degrees / file units)")
      .def_property_readonly("frames", &motion::Motion::frames)
      .def_property_readonly("fps", &motion::Motion::fps)
      .def_readwrite("frame_time", &motion::Motion::frame_time)
      .def_property_readonly("duration", &motion::Motion::duration)
      .def_readwrite("channels", &motion::Motion::channels, "[F][C] channel values")
      .def_property_readonly("joint_names", [](const motion::Motion& mo) {
        std::vector<std::string> n;
        for (const auto& j : mo.skeleton.joints) n.push_back(j.name);
        return n;
      }, "names of all joints, End Sites included (named <parent>_end)")
      .def_property_readonly("parents", [](const motion::Motion& mo) {
        std::vector<int> p;
        for (const auto& j : mo.skeleton.joints) p.push_back(j.parent);
        return p;
      })
      .def_property_readonly("end_site", [](const motion::Motion& mo) {
        std::vector<bool> e;
        for (const auto& j : mo.skeleton.joints) e.push_back(j.end_site);
        return e;
      })
      .def_property_readonly("offsets", [](const motion::Motion& mo) {
        RowMatrix o(static_cast<Eigen::Index>(mo.skeleton.joints.size()), 3);
        for (size_t j = 0; j < mo.skeleton.joints.size(); ++j) o.row(static_cast<Eigen::Index>(j)) = mo.skeleton.joints[j].offset.transpose();
        return o;
      }, "[J][3] rest offsets from the parent")
      .def_property_readonly("joint_channels", [](const motion::Motion& mo) {
        std::vector<std::vector<std::string>> c;
        for (const auto& j : mo.skeleton.joints) {
          c.emplace_back();
          for (auto ch : j.channels) c.back().push_back(motion::channel_name(ch));
        }
        return c;
      });

  m.def("read_bvh", &motion::read_bvh, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
        "Reads a BVH file; raises InputError naming the file and line on malformed input.");
  m.def("parse_bvh", &motion::parse_bvh, py::arg("text"), py::arg("source_name") = "<bvh>");
  m.def("format_bvh", &motion::format_bvh, py::arg("motion"), py::arg("precision") = 6);
  m.def("write_bvh", &motion::write_bvh, py::arg("path"), py::arg("motion"), py::arg("precision") = 6,
        py::call_guard<py::gil_scoped_release>(), "Writes a BVH file atomically.");
  m.def("resample", &motion::resample, py::arg("motion"), py::arg("fps"), py::call_guard<py::gil_scoped_release>(),
        "Resamples to another frame rate (slerp rotations, lerp translations); keeps start and duration.");
  m.def("world_positions", [](const motion::Motion& mo) {
    motion::WorldPose w;
    {
      py::gil_scoped_release nogil;
      w = motion::forward_kinematics(mo.skeleton, motion::decode(mo));
    }
    return positions_array(w);
  }, py::arg("motion"), "Forward kinematics: [F][J][3] world joint positions (End Sites included).");
  m.def("world_rotations", [](const motion::Motion& mo) {
    motion::WorldPose w;
    {
      py::gil_scoped_release nogil;
      w = motion::forward_kinematics(mo.skeleton, motion::decode(mo));
    }
    return quaternion_array(w.rotations, w.frames, w.joints);
  }, py::arg("motion"), "[F][J][4] world joint rotations as quaternions (w, x, y, z).");
  m.def("local_rotations", [](const motion::Motion& mo) {
    const motion::LocalPose p = motion::decode(mo);
    return quaternion_array(p.rotations, p.frames, p.joints);
  }, py::arg("motion"), "[F][J][4] local joint rotations as quaternions (w, x, y, z).");
  m.def("pose_vectors", [](const motion::Motion& mo, const std::vector<std::string>& joints) {
    motion::PoseVectorConfig cfg;
    cfg.joints = joints;
    const motion::PoseLayout layout = motion::make_pose_layout(mo.skeleton, cfg);
    RowMatrix Y = motion::to_pose_vectors(mo.skeleton, motion::decode(mo), layout);
    std::vector<std::string> names;
    for (int j : layout.joints) names.push_back(mo.skeleton.joints[static_cast<size_t>(j)].name);
    return py::make_tuple(Y, names);
  }, py::arg("motion"), py::arg("joints") = std::vector<std::string>{},
        "Pose vectors [F][3*J] (exp maps, root heading and translation removed) and the covered joint names.");
  m.def("motion_from_pose_vectors", [](const motion::Motion& base, const RowMatrix& Y, const std::vector<std::string>& joints,
                                       double fps) {
    if (!(fps > 0)) throw std::invalid_argument("fps must be positive");
    motion::PoseVectorConfig cfg;
    cfg.joints = joints;
    const motion::PoseLayout layout = motion::make_pose_layout(base.skeleton, cfg);
    motion::Motion out;
    out.skeleton = base.skeleton;
    out.frame_time = 1.0 / fps;
    out.channels = motion::encode(base.skeleton, motion::from_pose_vectors(base.skeleton, Y, layout, motion::decode(base)));
    return out;
  }, py::arg("base"), py::arg("Y"), py::arg("joints"), py::arg("fps"),
        "Inverse of pose_vectors: Y [F][3*J] -> Motion on base's skeleton at fps; uncovered joints and the root\n"
        "translation come from base's first frame (e.g. Model.skeleton).");
  m.def("annotate", [](const motion::Motion& mo, double threshold, const std::string& left, const std::string& right,
                       const std::string& scheme) {
    return annotation_dict(motion::annotate(mo, annotation_config(threshold, left, right, scheme)), mo.skeleton);
  }, py::arg("motion"), py::arg("threshold") = motion::AnnotationConfig{}.threshold, py::arg("left_wrist") = "",
        py::arg("right_wrist") = "", py::arg("scheme") = "wrist-height",
        "Annotation of every frame: dict(labels, lift [F][2], wrist_speed [F] (arm lengths/s), segments, wrists).\n"
        "scheme: 'wrist-height' (the paper's gesture / non-gesture) or 'activity' (rest / low / high activity).");
  m.def("annotate_bvh", [](const std::string& path, double fps, double threshold, const std::string& scheme) {
    motion::Motion mo;
    motion::Annotation a;
    const motion::AnnotationConfig config = annotation_config(threshold, "", "", scheme);
    {
      py::gil_scoped_release nogil;
      mo = motion::resample(motion::read_bvh(path), fps);
      a = motion::annotate(mo, config, path);
    }
    return annotation_dict(a, mo.skeleton);
  }, py::arg("path"), py::arg("fps") = 15.0, py::arg("threshold") = motion::AnnotationConfig{}.threshold,
        py::arg("scheme") = "wrist-height", "Reads a BVH file, resamples to fps and annotates it (see annotate).");
}

// ---- audio (features) -----------------------------------------------------------------------------------
py::dict feature_track_dict(const audio::FeatureTrack& t) {
  using audio::FeatureTrack;
  py::dict d;
  const RowMatrix values = t.values, normalized = t.normalized;
  d["values"] = values;
  d["normalized"] = normalized;
  py::array_t<bool> speaking(static_cast<py::ssize_t>(t.speaking.size())), voiced(static_cast<py::ssize_t>(t.voiced.size()));
  for (size_t k = 0; k < t.speaking.size(); ++k) {
    speaking.mutable_at(static_cast<py::ssize_t>(k)) = t.speaking[k] != 0;
    voiced.mutable_at(static_cast<py::ssize_t>(k)) = t.voiced[k] != 0;
  }
  d["speaking"] = speaking;
  d["voiced"] = voiced;
  d["f0"] = Eigen::VectorXd(t.f0_hz);
  py::list names;
  for (const char* n : FeatureTrack::names) names.append(n);
  d["names"] = names;
  d["fps"] = t.fps;
  d["duration_s"] = t.duration_s;
  py::dict stats;
  stats["mean"] = Eigen::VectorXd(t.stats.mean);
  stats["std"] = Eigen::VectorXd(t.stats.stddev);
  stats["count"] = Eigen::VectorXd(t.stats.count);
  d["stats"] = stats;
  py::dict cal;
  cal["log_naq_median"] = t.calibration.log_naq_median;
  cal["log_naq_scale"] = t.calibration.log_naq_scale;
  cal["peak_slope_median"] = t.calibration.peak_slope_median;
  cal["peak_slope_scale"] = t.calibration.peak_slope_scale;
  cal["frames"] = t.calibration.frames;
  d["calibration"] = cal;
  py::dict src;
  src["sample_rate"] = t.source.source_rate;
  src["channels"] = t.source.channels;
  src["frames"] = t.source.source_frames;
  src["format"] = t.source.format;
  d["source"] = src;
  d["analysis_frames"] = t.analysis_frames;
  d["voiced_cycles"] = t.voiced_cycles;
  return d;
}

// FeatureConfig from keyword overrides, e.g. {"pitch_min_hz": 75}; unknown keys are errors.
audio::FeatureConfig feature_config(double fps, const py::dict& overrides) {
  audio::FeatureConfig c;
  c.fps = fps;
  const std::map<std::string, double*> fields = {
      {"analysis_rate", &c.analysis_rate},
      {"hop_s", &c.hop_s},
      {"pitch_min_hz", &c.pitch.min_hz},
      {"pitch_max_hz", &c.pitch.max_hz},
      {"voicing_threshold", &c.pitch.voicing_threshold},
      {"silence_threshold", &c.pitch.silence_threshold},
      {"octave_cost", &c.pitch.octave_cost},
      {"octave_jump_cost", &c.pitch.octave_jump_cost},
      {"voiced_unvoiced_cost", &c.pitch.voiced_unvoiced_cost},
      {"activity_range_db", &c.activity_range_db},
      {"activity_snr_db", &c.activity_snr_db},
      {"activity_headroom_db", &c.activity_headroom_db},
      {"gap_fill_s", &c.gap_fill_s},
      {"hangover_s", &c.hangover_s},
      {"tenseness_width", &c.tenseness_width},
  };
  for (const auto& item : overrides) {
    const std::string key = py::str(item.first);
    if (key == "calibration") {  // a speaker's calibration dict, as returned in result["calibration"]
      const py::dict cal = item.second.cast<py::dict>();
      c.use_given_calibration = true;
      c.calibration.log_naq_median = cal["log_naq_median"].cast<double>();
      c.calibration.log_naq_scale = cal["log_naq_scale"].cast<double>();
      c.calibration.peak_slope_median = cal["peak_slope_median"].cast<double>();
      c.calibration.peak_slope_scale = cal["peak_slope_scale"].cast<double>();
      if (cal.contains("frames")) c.calibration.frames = cal["frames"].cast<long>();
      continue;
    }
    const auto it = fields.find(key);
    if (it == fields.end()) throw std::invalid_argument("unknown feature option '" + key + "'");
    *it->second = item.second.cast<double>();
  }
  return c;
}

void bind_audio(py::module_& m) {
  m.def(
      "compute_features",
      [](const std::string& path, double fps, const py::object& progress, const py::dict& options) {
        const audio::FeatureConfig config = feature_config(fps, options);
        const Progress p = make_progress(progress);
        audio::FeatureTrack t;
        {
          py::gil_scoped_release release;
          t = audio::compute_features_file(path, config, p);
        }
        return feature_track_dict(t);
      },
      py::arg("path"), py::arg("fps") = 15.0, py::arg("progress") = py::none(), py::arg("options") = py::dict(),
      "Speech features of an audio file (any format libsndfile reads), one row per motion frame.\n"
      "Row k stands for time k/fps; T = ceil(duration * fps). Returns a dict: values [T][9] (columns `names`,\n"
      "the paper's order, 0 where not speaking), normalized [T][9], speaking [T], voiced [T], f0 [T] (tracker,\n"
      "0 unvoiced), stats {mean, std, count}, calibration (tenseness), source, fps, duration_s.\n"
      "progress(fraction, stage) may return False to cancel (raises Cancelled). options: overrides of the\n"
      "FeatureConfig defaults (pitch_min_hz, pitch_max_hz, voicing_threshold, silence_threshold, octave_cost,\n"
      "octave_jump_cost, voiced_unvoiced_cost, hop_s, activity_*_db, gap_fill_s, hangover_s, tenseness_width,\n"
      "calibration={...} to reuse a speaker's tenseness calibration). See docs/features.md.");
  m.def(
      "compute_features_samples",
      [](py::array_t<float, py::array::c_style | py::array::forcecast> samples, double sample_rate, double fps,
         const py::object& progress, const py::dict& options) {
        if (samples.ndim() != 1 && samples.ndim() != 2)
          throw std::invalid_argument("samples must be [n] (mono) or [n][channels], got " +
                                      std::to_string(samples.ndim()) + " dimensions");
        const size_t n = static_cast<size_t>(samples.shape(0));
        const int channels = samples.ndim() == 2 ? static_cast<int>(samples.shape(1)) : 1;
        if (channels < 1) throw std::invalid_argument("samples: [n][channels] needs channels >= 1");
        const audio::FeatureConfig config = feature_config(fps, options);
        const Progress p = make_progress(progress);
        audio::FeatureTrack t;
        {
          py::gil_scoped_release release;
          t = audio::compute_features_samples(samples.data(), n, channels, sample_rate, config, p);
        }
        return feature_track_dict(t);
      },
      py::arg("samples"), py::arg("sample_rate"), py::arg("fps") = 15.0, py::arg("progress") = py::none(),
      py::arg("options") = py::dict(),
      "As compute_features, for samples in memory: float32 [n] or interleaved [n][channels] (mixed down),\n"
      "at sample_rate Hz (resampled to 16 kHz). For formats decoded elsewhere, e.g. Blender's aud.");
}


// ---- crf ------------------------------------------------------------------------------------------------
// Training options by name, strictly (an unknown key is a typo): every field of crf::TrainConfig.
crf::TrainConfig crf_train_config(const py::dict& options) {
  crf::TrainConfig c;
  for (const auto& item : options) {
    const std::string key = py::cast<std::string>(item.first);
    const py::handle v = item.second;
    if (key == "context") c.observation.context = v.cast<int>();
    else if (key == "lag") c.observation.lag = v.cast<int>();
    else if (key == "values") c.observation.values = v.cast<bool>();
    else if (key == "deltas") c.observation.deltas = v.cast<bool>();
    else if (key == "bins") c.observation.bins = v.cast<int>();
    else if (key == "l2") c.l2 = v.cast<double>();
    else if (key == "transitions") c.transitions = v.cast<bool>();
    else if (key == "holdout_fraction") c.holdout_fraction = v.cast<double>();
    else if (key == "patience") c.patience = v.cast<int>();
    else if (key == "max_iterations") c.lbfgs.max_iterations = v.cast<int>();
    else if (key == "max_evaluations") c.lbfgs.max_evaluations = v.cast<int>();
    else if (key == "gradient_tolerance") c.lbfgs.gradient_tolerance = v.cast<double>();
    else if (key == "relative_decrease") c.lbfgs.relative_decrease = v.cast<double>();
    else if (key == "past") c.lbfgs.past = v.cast<int>();
    else if (key == "history") c.lbfgs.history = v.cast<int>();
    else throw std::invalid_argument("crf_train: unknown option '" + key + "'");
  }
  c.check();
  return c;
}

py::dict crf_config_dict(const crf::CrfModel& model) {
  const crf::ObservationConfig& o = model.observations.config();
  py::dict d;
  d["context"] = o.context;
  d["lag"] = o.lag;
  d["values"] = o.values;
  d["deltas"] = o.deltas;
  d["bins"] = o.bins;
  d["input_dimension"] = model.observations.input_dimension();
  return d;
}

void bind_crf(py::module_& m) {
  using crf::CrfModel;
  py::class_<CrfModel>(m, "CrfModel", "A trained linear-chain CRF (speech features -> per-frame labels)")
      .def_property_readonly("num_labels", &CrfModel::num_labels)
      .def_readonly("label_names", &CrfModel::label_names)
      .def_readonly("state_weights", &CrfModel::state_weights, "[F][K]; row 0 is the per-label bias")
      .def_property_readonly("transition", [](const CrfModel& c) { return c.chain.transition; }, "[K][K] prev -> next")
      .def_property_readonly("start", [](const CrfModel& c) { return c.chain.start; })
      .def_property_readonly("end", [](const CrfModel& c) { return c.chain.end; })
      .def_property_readonly("config", &crf_config_dict, "observation settings the model was trained with")
      .def(
          "predict",
          [](const CrfModel& c, const Eigen::Ref<const Eigen::MatrixXd>& features) {
            crf::Prediction p;
            {
              py::gil_scoped_release release;
              p = c.predict(features);
            }
            py::dict d;
            d["labels"] = py::array_t<int>(static_cast<py::ssize_t>(p.labels.size()), p.labels.data());
            d["marginals"] = RowMatrix(p.marginals);
            d["log_partition"] = p.log_partition;
            d["path_log_probability"] = p.path_log_probability;
            return d;
          },
          py::arg("features"),
          "features [T][D] float64 -> dict(labels [T] Viterbi path, marginals [T][K] p(y_t = k | x),\n"
          "log_partition, path_log_probability).")
      .def("to_bytes", [](const CrfModel& c) { return py::bytes(crf::save_crf_bytes(c)); },
           "The versioned CRF byte format (docs/crf.md).")
      .def_static("from_bytes", [](const py::bytes& b) { return crf::load_crf_bytes(std::string(b)); }, py::arg("data"),
                  "Inverse of to_bytes; raises InputError on damaged or unknown data.")
      .def("save", [](const CrfModel& c, const std::string& path) { crf::save_crf_file(c, path); }, py::arg("path"))
      .def_static("load", &crf::load_crf_file, py::arg("path"));

  m.def(
      "crf_train",
      [](const py::list& features, const py::list& labels, const std::vector<std::string>& label_names,
         const py::dict& options, const py::object& progress, const py::object& log) {
        if (features.size() != labels.size())
          throw std::invalid_argument("crf_train: " + std::to_string(features.size()) + " feature arrays but " +
                                      std::to_string(labels.size()) + " label arrays");
        std::vector<Eigen::MatrixXd> x;
        std::vector<std::vector<int>> y;
        for (size_t n = 0; n < features.size(); ++n) {
          x.push_back(features[n].cast<Eigen::MatrixXd>());
          const auto a = py::array_t<int, py::array::c_style | py::array::forcecast>::ensure(labels[n]);
          if (!a || a.ndim() != 1) throw std::invalid_argument("crf_train: labels[" + std::to_string(n) + "] must be [T]");
          y.emplace_back(a.data(), a.data() + a.shape(0));
        }
        const crf::TrainConfig config = crf_train_config(options);
        const Progress p = make_progress(progress);
        std::function<void(const crf::TrainingLogEntry&)> on_log;
        if (!log.is_none())
          on_log = [&log](const crf::TrainingLogEntry& e) {
            py::gil_scoped_acquire gil;
            log(e.iteration, e.loss, e.gradient_norm, e.heldout_loss, e.seconds);
          };
        crf::TrainResult r;
        {
          py::gil_scoped_release release;
          r = crf::train_crf(x, y, label_names, config, on_log, p);
        }
        if (r.cancelled) throw Cancelled();
        py::dict info;
        py::list entries;
        for (const auto& e : r.log) {
          py::dict d;
          d["iteration"] = e.iteration;
          d["loss"] = e.loss;
          d["gradient_norm"] = e.gradient_norm;
          d["heldout_loss"] = e.heldout_loss;
          d["evaluations"] = e.evaluations;
          d["seconds"] = e.seconds;
          entries.append(d);
        }
        info["log"] = entries;
        info["stop_reason"] = r.stop_reason;
        info["best_iteration"] = r.best_iteration;
        info["converged"] = r.converged;
        info["seconds"] = r.seconds;
        info["training_frames"] = r.training_frames;
        info["heldout_frames"] = r.heldout_frames;
        return py::make_tuple(std::move(r.model), info);
      },
      py::arg("features"), py::arg("labels"), py::arg("label_names") = std::vector<std::string>{"non-gesture", "gesture"},
      py::arg("options") = py::dict(), py::arg("progress") = py::none(), py::arg("log") = py::none(),
      "Trains a linear-chain CRF. features: list of [T_n][D] arrays, labels: list of [T_n] int arrays in\n"
      "[0, len(label_names)). options (all optional): context, lag, values, deltas, bins, l2, transitions,\n"
      "holdout_fraction, patience, max_iterations, max_evaluations, gradient_tolerance, relative_decrease, past,\n"
      "history (docs/crf.md). log(iteration, loss, gradient_norm, heldout_loss, seconds) is called per iteration.\n"
      "Returns (CrfModel, info dict with log, stop_reason, best_iteration, converged, seconds). progress may\n"
      "return False to cancel (raises Cancelled).");
}


// ---- gp / gpdm ------------------------------------------------------------------------------------------
py::dict gp_iteration_dict(const optim::IterationLog& l) {
  py::dict d;
  d["iteration"] = l.iteration;
  d["value"] = l.value;
  d["gradient_norm"] = l.gradient_norm;
  d["step"] = l.step;
  d["evaluations"] = l.evaluations;
  d["seconds"] = l.seconds;
  return d;
}

py::dict gp_report_dict(const gp::GpdmTrainingReport& r) {
  py::dict d;
  d["iterations"] = r.iterations;
  d["evaluations"] = r.evaluations;
  d["initial_value"] = r.initial_value;
  d["final_value"] = r.final_value;
  d["seconds"] = r.seconds;
  d["converged"] = r.converged;
  d["cancelled"] = r.cancelled;
  d["stop_reason"] = r.stop_reason;
  d["buffer_bytes"] = r.buffer_bytes;
  d["warm_start_frames"] = r.warm_start_frames;
  d["warm_start_iterations"] = r.warm_start_iterations;
  d["warm_start_evaluations"] = r.warm_start_evaluations;
  d["warm_start_seconds"] = r.warm_start_seconds;
  py::list checks;
  for (const auto& c : r.validation) {
    py::dict e;
    e["iteration"] = c.iteration;
    e["seconds"] = c.seconds;
    e["objective"] = c.objective;
    e["rms"] = c.rms;
    checks.append(e);
  }
  d["validation"] = checks;
  d["best_validation_iteration"] = r.best_validation_iteration;
  d["best_validation_rms"] = r.best_validation_rms;
  d["early_stopped"] = r.early_stopped;
  d["validation_seconds"] = r.validation_seconds;
  py::list log;
  for (const auto& l : r.log) log.append(gp_iteration_dict(l));
  d["log"] = log;
  return d;
}

py::dict gp_arrays_dict(const std::map<std::string, Eigen::MatrixXd>& a) {
  py::dict d;
  for (const auto& [k, v] : a) d[py::str(k)] = RowMatrix(v);
  return d;
}

std::map<std::string, Eigen::MatrixXd> gp_arrays_from(const py::dict& d) {
  std::map<std::string, Eigen::MatrixXd> a;
  for (auto item : d) {
    auto arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(item.second);
    if (!arr) throw std::invalid_argument("from_arrays: every value must be a numeric array");
    Eigen::MatrixXd m;
    if (arr.ndim() == 2) {
      m = Eigen::Map<const RowMatrix>(arr.data(), arr.shape(0), arr.shape(1));
    } else if (arr.ndim() <= 1) {
      m = Eigen::Map<const RowMatrix>(arr.data(), 1, arr.size());
    } else {
      throw std::invalid_argument("from_arrays: arrays must be at most 2-D");
    }
    a[item.first.cast<std::string>()] = m;
  }
  return a;
}

py::dict gp_steps_dict(const gp::StepStatistics& s) {
  py::dict d;
  d["mean"] = s.mean;
  d["median"] = s.median;
  d["p95"] = s.p95;
  d["max"] = s.max;
  d["mean_acceleration_ratio"] = s.mean_acceleration_ratio;
  return d;
}

void bind_gp(py::module_& m) {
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
      .def_readonly("sequence_lengths", &gp::GpdmModel::sequence_lengths)
      .def_readonly("mapping", &gp::GpdmModel::mapping)
      .def_readonly("dynamics", &gp::GpdmModel::dynamics)
      .def_property_readonly("latent_dim", &gp::GpdmModel::latent_dim)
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
      .def("arrays", [](const gp::GpdmModel& g) { return gp_arrays_dict(g.arrays()); },
           "Named arrays (dict str -> 2-D float array) holding the whole model.")
      .def_static("from_arrays", [](const py::dict& d) { return gp::GpdmModel::from_arrays(gp_arrays_from(d)); },
                  py::arg("arrays"), "Rebuilds a model from arrays().");
  m.def(
      "train_gpdm",
      [](const Eigen::MatrixXd& Y, const std::vector<int>& lengths, int latent_dim, double dynamics_weight,
         bool balanced, int inducing_points, int max_iterations, double gradient_tolerance, bool learn_scales,
         bool mapping_bias, int blas_threads, double min_dimension_sd, double relative_decrease,
         int relative_decrease_window, int lbfgs_history, bool profile_scales, int warm_start_stride,
         bool fix_latent_scale, double mapping_snr, bool fix_dynamics_kernel, int warm_start_iterations,
         const std::optional<Eigen::MatrixXd>& validation_poses, int validation_interval, int validation_patience,
         double validation_min_improvement, int validation_projection_iterations, const py::object& on_iteration,
         const py::object& progress) {
        gp::GpdmConfig c;
        c.validation_interval = validation_interval;
        c.validation_patience = validation_patience;
        c.validation_min_improvement = validation_min_improvement;
        c.validation_projection_iterations = validation_projection_iterations;
        c.min_dimension_sd = min_dimension_sd;
        c.relative_decrease = relative_decrease;
        c.relative_decrease_window = relative_decrease_window;
        c.lbfgs_history = lbfgs_history;
        c.profile_scales = profile_scales;
        c.warm_start_stride = warm_start_stride;
        c.fix_latent_scale = fix_latent_scale;
        c.mapping_snr = mapping_snr;
        c.fix_dynamics_kernel = fix_dynamics_kernel;
        c.warm_start_iterations = warm_start_iterations;
        c.latent_dim = latent_dim;
        c.dynamics_weight = dynamics_weight;
        c.balanced = balanced;
        c.inducing_points = inducing_points;
        c.max_iterations = max_iterations;
        c.max_evaluations = std::max(10, 5 * max_iterations);
        c.gradient_tolerance = gradient_tolerance;
        c.learn_scales = learn_scales;
        c.mapping_bias = mapping_bias;
        c.blas_threads = blas_threads;
        optim::IterationCallback cb;
        if (!on_iteration.is_none()) {
          auto holder = std::shared_ptr<py::object>(new py::object(on_iteration), [](py::object* o) {
            py::gil_scoped_acquire gil;
            delete o;
          });
          cb = [holder](const optim::IterationLog& l) {
            py::gil_scoped_acquire gil;
            py::object r = (*holder)(gp_iteration_dict(l));
            return r.is_none() ? true : r.cast<bool>();
          };
        }
        const Progress pr = make_progress(progress);
        gp::GpdmTrainingReport report;
        gp::GpdmModel model;
        {
          py::gil_scoped_release nogil;
          model = gp::GpdmModel::train(Y, lengths, c, cb, pr, &report,
                                       validation_poses ? *validation_poses : Eigen::MatrixXd());
        }
        return py::make_tuple(std::move(model), gp_report_dict(report));
      },
      py::arg("Y"), py::arg("sequence_lengths"), py::arg("latent_dim") = 9, py::arg("dynamics_weight") = 1.0,
      py::arg("balanced") = false, py::arg("inducing_points") = 0, py::arg("max_iterations") = 300,
      py::arg("gradient_tolerance") = 1e-4, py::arg("learn_scales") = true, py::arg("mapping_bias") = true,
      py::arg("blas_threads") = 2, py::arg("min_dimension_sd") = gp::GpdmConfig{}.min_dimension_sd,
      py::arg("relative_decrease") = gp::GpdmConfig{}.relative_decrease,
      py::arg("relative_decrease_window") = gp::GpdmConfig{}.relative_decrease_window,
      py::arg("lbfgs_history") = gp::GpdmConfig{}.lbfgs_history,
      py::arg("profile_scales") = gp::GpdmConfig{}.profile_scales,
      py::arg("warm_start_stride") = gp::GpdmConfig{}.warm_start_stride,
      py::arg("fix_latent_scale") = gp::GpdmConfig{}.fix_latent_scale,
      py::arg("mapping_snr") = gp::GpdmConfig{}.mapping_snr,
      py::arg("fix_dynamics_kernel") = gp::GpdmConfig{}.fix_dynamics_kernel,
      py::arg("warm_start_iterations") = gp::GpdmConfig{}.warm_start_iterations,
      py::arg("validation_poses") = py::none(), py::arg("validation_interval") = gp::GpdmConfig{}.validation_interval,
      py::arg("validation_patience") = gp::GpdmConfig{}.validation_patience,
      py::arg("validation_min_improvement") = gp::GpdmConfig{}.validation_min_improvement,
      py::arg("validation_projection_iterations") = gp::GpdmConfig{}.validation_projection_iterations,
      py::arg("on_iteration") = py::none(), py::arg("progress") = py::none(),
      "Trains a GPDM on poses Y [N][D] made of consecutive sequences (lengths sum to N). dynamics_weight 0 =\n"
      "GPLVM; balanced = weight D/Q; inducing_points > 0 = sparse DTC model. validation_poses [M][D] (frames\n"
      "not in Y) turn on held-out early stopping: checked every validation_interval iterations, stopped after\n"
      "validation_patience checks without a validation_min_improvement relative gain, best check returned.\n"
      "on_iteration(dict) -> False stops early (with validation: the best check is returned);\n"
      "progress(fraction, stage) -> False cancels (the lowest-objective point so far is returned).\n"
      "Returns (GpdmModel, report dict with iterations, seconds, stop_reason, log, validation,\n"
      "best_validation_iteration, early_stopped, ...).");
  py::class_<gp::SecondOrderPredictor>(m, "LatentPredictor",
                                       "Second-order latent GP predictor: forward f(x_{t-2}, x_{t-1}) -> x_t or "
                                       "backward g(x_{t+2}, x_{t+1}) -> x_t")
      .def("predict", &gp::SecondOrderPredictor::predict, py::arg("a"), py::arg("b"))
      .def_property_readonly("backward", [](const gp::SecondOrderPredictor& p) {
        return p.direction == gp::PredictorDirection::kBackward;
      })
      .def("arrays", [](const gp::SecondOrderPredictor& p, const std::string& prefix) {
        return gp_arrays_dict(p.arrays(prefix));
      }, py::arg("prefix"))
      .def_static("from_arrays", [](const py::dict& d, const std::string& prefix) {
        return gp::SecondOrderPredictor::from_arrays(gp_arrays_from(d), prefix);
      }, py::arg("arrays"), py::arg("prefix"));
  m.def(
      "train_latent_predictor",
      [](const Eigen::MatrixXd& X, const std::vector<int>& lengths, bool backward, int max_pairs, int max_iterations,
         const py::object& progress) {
        gp::PredictorConfig c;
        c.max_training_pairs = max_pairs;
        c.max_iterations = max_iterations;
        const Progress pr = make_progress(progress);
        py::gil_scoped_release nogil;
        return gp::SecondOrderPredictor::train(
            X, lengths, backward ? gp::PredictorDirection::kBackward : gp::PredictorDirection::kForward, c, pr);
      },
      py::arg("X"), py::arg("sequence_lengths"), py::arg("backward") = false, py::arg("max_training_pairs") = 2000,
      py::arg("max_iterations") = 100, py::arg("progress") = py::none(),
      "Trains the forward (or backward) second-order latent predictor on latent paths X [N][Q].");
  m.def("latent_path_statistics", [](const Eigen::MatrixXd& X, const std::vector<int>& lengths) {
    return gp_steps_dict(gp::step_statistics(X, lengths));
  }, py::arg("X"), py::arg("sequence_lengths"),
        "Step lengths |x_t - x_{t-1}| inside sequences: dict(mean, median, p95, max, mean_acceleration_ratio).");
}

// ---- synth ----------------------------------------------------------------------------------------------
// Python callables (a, b) -> [Q] as latent predictors; the GIL is re-acquired per call (synthesis runs
// without it). A Python exception inside is rethrown to the caller.
class PyPredictor final : public synth::LatentPredictor {
 public:
  explicit PyPredictor(const py::object& fn)
      : fn_(new py::object(fn), [](py::object* o) {
          py::gil_scoped_acquire gil;
          delete o;
        }) {
    if (!PyCallable_Check(fn.ptr())) throw std::invalid_argument("predictor must be callable (a, b) -> array [Q]");
  }
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override {
    py::gil_scoped_acquire gil;
    return (*fn_)(a, b).cast<Eigen::VectorXd>();
  }

 private:
  std::shared_ptr<py::object> fn_;
};

synth::SegmentTable segment_table_from(const Eigen::Ref<const RowMatrix>& latent,
                                       const Eigen::Ref<const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>& segments) {
  if (segments.cols() != 4)
    throw std::invalid_argument("segments must be [S][4] int rows (label, sequence, start, length), got " +
                                std::to_string(segments.cols()) + " columns");
  synth::SegmentTable table;
  table.latent = latent;
  for (Eigen::Index s = 0; s < segments.rows(); ++s)
    table.segments.push_back({segments(s, 0), segments(s, 1), segments(s, 2), segments(s, 3)});
  table.check();
  return table;
}

py::dict synthesis_dict(const synth::SynthesisResult& r) {
  py::dict d;
  d["latent"] = RowMatrix(r.latent);
  d["chosen_segments"] = r.chosen_segments;
  py::list pieces, transitions;
  for (const auto& p : r.pieces) {
    py::dict e;
    e["run"] = p.run;
    e["label"] = p.label;
    e["output_start"] = p.output_start;
    e["output_length"] = p.output_length;
    e["segment"] = p.segment;
    e["source_start"] = p.source_start;
    e["source_length"] = p.source_length;
    e["dropped"] = p.dropped;
    pieces.append(e);
  }
  for (const auto& t : r.transitions) {
    py::dict e;
    e["to_piece"] = t.to_piece;
    e["output_start"] = t.output_start;
    e["length"] = t.length;
    e["tries"] = t.tries;
    e["mean_square_step"] = t.mean_square_step;
    e["mean_square_disagreement"] = t.mean_square_disagreement;
    e["accepted"] = t.accepted;
    e["held_start"] = t.held_start;
    transitions.append(e);
  }
  d["pieces"] = pieces;
  d["transitions"] = transitions;
  d["transition_threshold"] = r.transition_threshold;
  return d;
}

void bind_synth(py::module_& m) {
  using synth::SynthesisConfig;
  py::class_<SynthesisConfig>(m, "SynthesisConfig", "Parameters of synthesize(); see docs/synthesis.md")
      .def(py::init<>())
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
      .def_property("beat_max_rate_change", [](const SynthesisConfig& c) { return c.beat.max_rate_change; },
                    [](SynthesisConfig& c, double v) { c.beat.max_rate_change = v; }, "beat timing: rate bound r")
      .def_property("beat_max_offset_frames", [](const SynthesisConfig& c) { return c.beat.max_offset_frames; },
                    [](SynthesisConfig& c, double v) { c.beat.max_offset_frames = v; }, "beat timing: offset bound")
      .def_property("beat_lag_frames", [](const SynthesisConfig& c) { return c.beat.lag_frames; },
                    [](SynthesisConfig& c, int v) { c.beat.lag_frames = v; }, "beat timing: motion follows speech by")
      .def_property("beat_rate_penalty", [](const SynthesisConfig& c) { return c.beat.rate_penalty; },
                    [](SynthesisConfig& c, double v) { c.beat.rate_penalty = v; }, "beat timing: cost of a rate change");

  m.def(
      "synthesize",
      [](const std::vector<int>& labels, const Eigen::Ref<const RowMatrix>& latent,
         const Eigen::Ref<const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>& segments,
         const py::object& forward, const py::object& backward, const SynthesisConfig& config,
         const py::object& progress) {
        const synth::SegmentTable table = segment_table_from(latent, segments);
        const PyPredictor f(forward), g(backward);
        const Progress p = make_progress(progress);
        synth::SynthesisResult r;
        {
          py::gil_scoped_release release;
          r = synth::synthesize(labels, table, f, g, config, p);
        }
        return synthesis_dict(r);
      },
      py::arg("labels"), py::arg("latent"), py::arg("segments"), py::arg("forward"), py::arg("backward"),
      py::arg("config") = SynthesisConfig(), py::arg("progress") = py::none(),
      "Latent path [T][Q] for a label track [T] (model frame rate), from training segments joined by the paper's\n"
      "GP interpolation (Chiu & Marsella 2014, 3.3). latent: training latent X [N][Q]; segments: int [S][4] rows\n"
      "(label, sequence, start row in X, length); forward(a=x[t-2], b=x[t-1]) and backward(a=x[t+2], b=x[t+1])\n"
      "return x[t] [Q]. Returns dict(latent, chosen_segments (-1: dropped by the fallback), pieces, transitions,\n"
      "transition_threshold). Decode after resample_latent. See docs/synthesis.md.");
  m.def(
      "synth_transition",
      [](const Eigen::Ref<const RowMatrix>& ends, int length, const py::object& forward, const py::object& backward) {
        if (ends.rows() != 4) throw std::invalid_argument("ends must be [4][Q]: path[0], path[1], path[M-2], path[M-1]");
        const synth::TransitionEnds e{ends.row(0).transpose(), ends.row(1).transpose(), ends.row(2).transpose(),
                                      ends.row(3).transpose()};
        const PyPredictor f(forward), g(backward);
        synth::TransitionPath t;
        {
          py::gil_scoped_release release;
          t = synth::interpolate_transition(e, length, f, g);
        }
        py::dict d;
        d["path"] = RowMatrix(t.path);
        d["forward"] = RowMatrix(t.forward);
        d["backward"] = RowMatrix(t.backward);
        d["mean_square_step"] = t.mean_square_step;
        d["mean_square_disagreement"] = t.mean_square_disagreement;
        return d;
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
      "build_segment_table",
      [](const std::vector<int>& frame_labels, const std::vector<int>& frame_sequence) {
        const synth::SegmentTable t =
            synth::build_segment_table(Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(frame_labels.size()), 0),
                                       frame_labels, frame_sequence);
        Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> s(
            static_cast<Eigen::Index>(t.segments.size()), 4);
        for (std::size_t i = 0; i < t.segments.size(); ++i)
          s.row(static_cast<Eigen::Index>(i)) << t.segments[i].label, t.segments[i].sequence, t.segments[i].start,
              t.segments[i].length;
        return s;
      },
      py::arg("frame_labels"), py::arg("frame_sequence"),
      "Segments [S][4] (label, sequence, start, length): the runs of equal labels inside each sequence.");
  m.def(
      "latent_step_statistics",
      [](const Eigen::Ref<const RowMatrix>& latent,
         const Eigen::Ref<const Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>& segments,
         double quantile) {
        const synth::LatentStepStatistics s = synth::latent_step_statistics(segment_table_from(latent, segments), quantile);
        py::dict d;
        d["count"] = s.count;
        d["mean_square_step"] = s.mean_square_step;
        d["quantile_square_step"] = s.quantile_square_step;
        d["latent_variance"] = s.latent_variance;
        return d;
      },
      py::arg("latent"), py::arg("segments"), py::arg("quantile") = SynthesisConfig{}.transition_threshold_quantile,
      "Squared latent steps inside segments: dict(count, mean_square_step, quantile_square_step, latent_variance).");
}

// ---- model (end to end) ---------------------------------------------------------------------------------
py::dict generated_dict(const model::Generated& g) {
  py::dict d;
  d["motion"] = g.motion;
  d["labels"] = py::array_t<int>(static_cast<py::ssize_t>(g.labels.size()), g.labels.data());
  d["marginals"] = g.marginals;
  d["latent"] = g.latent;
  py::array_t<bool> speaking(static_cast<py::ssize_t>(g.speaking.size()));
  for (size_t k = 0; k < g.speaking.size(); ++k) speaking.mutable_at(static_cast<py::ssize_t>(k)) = g.speaking[k] != 0;
  d["speaking"] = speaking;
  d["duration_s"] = g.duration_s;
  return d;
}

model::GenerateOptions generate_options(double fps, std::uint64_t seed, bool beat_timing) {
  model::GenerateOptions o;
  o.fps = fps;
  o.synthesis.seed = seed;
  o.synthesis.beat_timing = beat_timing;
  return o;
}

void bind_model(py::module_& m) {
  py::class_<model::CoverbalModel, std::shared_ptr<model::CoverbalModel>>(m, "Model",
      "A trained Coverbal model (speech->annotation CRF + annotation->motion GPDM). Load with load_model().")
      .def_readonly("fps", &model::CoverbalModel::fps, "model frame rate (labels, latent path)")
      .def_readonly("label_names", &model::CoverbalModel::label_names)
      .def_property_readonly("annotation_scheme", [](const model::CoverbalModel& mo) {
        return std::string(motion::annotation_scheme_name(mo.annotation.scheme));
      }, "how the training frames were labelled: 'wrist-height' or 'activity'")
      .def_readonly("pose_joints", &model::CoverbalModel::pose_joints)
      .def_readonly("has_speech_model", &model::CoverbalModel::has_speech_model)
      .def_readonly("provenance_json", &model::CoverbalModel::provenance_json)
      .def_property_readonly("skeleton", [](const model::CoverbalModel& mo) { return mo.base; },
                             "the training skeleton with its base pose, as a one-frame Motion")
      .def_property_readonly("latent", [](const model::CoverbalModel& mo) { return mo.gpdm.X; }, "[N][Q] training latent points")
      .def_property_readonly("frame_labels", [](const model::CoverbalModel& mo) { return mo.frame_labels; })
      .def("save", &model::CoverbalModel::save, py::arg("path"), py::call_guard<py::gil_scoped_release>(),
           "Writes the model file atomically.");
  m.def("load_model", [](const std::string& path) {
    py::gil_scoped_release nogil;
    return std::make_shared<model::CoverbalModel>(model::CoverbalModel::load(path));
  }, py::arg("path"), "Loads a model file; raises InputError naming the file on damage or a wrong version.");
  m.def("generate", [](const model::CoverbalModel& mo, const std::string& path, double fps, std::uint64_t seed,
                       const py::object& progress, bool beat_timing) {
    const Progress p = make_progress(progress);
    model::Generated g;
    {
      py::gil_scoped_release nogil;
      audio::FeatureConfig fc;
      fc.fps = mo.fps;
      const audio::FeatureTrack ft = audio::compute_features_file(path, fc, p.sub(0.0, 0.4));
      if (ft.values.rows() == 0) throw InputError(path, "audio holds no samples");
      g = model::generate_from_features(mo, ft, generate_options(fps, seed, beat_timing), p.sub(0.4, 1.0));
    }
    return generated_dict(g);
  }, py::arg("model"), py::arg("path"), py::arg("fps") = 30.0, py::arg("seed") = 0, py::arg("progress") = py::none(),
        py::arg("beat_timing") = false,
        "Speech file -> gestures (beat_timing: re-time segments to the speech's loudness). Returns dict(motion: Motion at fps on the training skeleton, labels [T] and\n"
        "marginals [T][K] at the model rate, latent [T][Q], speaking [T], duration_s).");
  m.def("generate_samples", [](const model::CoverbalModel& mo, py::array_t<float, py::array::c_style | py::array::forcecast> samples,
                               double sample_rate, double fps, std::uint64_t seed, const py::object& progress,
                               bool beat_timing) {
    if (samples.ndim() != 1 && samples.ndim() != 2) throw std::invalid_argument("samples must be [n] or [n][channels]");
    const size_t n = static_cast<size_t>(samples.shape(0));
    const int channels = samples.ndim() == 2 ? static_cast<int>(samples.shape(1)) : 1;
    const Progress p = make_progress(progress);
    model::Generated g;
    {
      py::gil_scoped_release nogil;
      audio::FeatureConfig fc;
      fc.fps = mo.fps;
      const audio::FeatureTrack ft = audio::compute_features_samples(samples.data(), n, channels, sample_rate, fc, p.sub(0.0, 0.4));
      if (ft.values.rows() == 0) throw std::invalid_argument("no audio samples");
      g = model::generate_from_features(mo, ft, generate_options(fps, seed, beat_timing), p.sub(0.4, 1.0));
    }
    return generated_dict(g);
  }, py::arg("model"), py::arg("samples"), py::arg("sample_rate"), py::arg("fps") = 30.0, py::arg("seed") = 0,
        py::arg("progress") = py::none(), py::arg("beat_timing") = false, "As generate, for samples in memory (e.g. decoded by Blender's aud).");
  m.def("generate_from_labels", [](const model::CoverbalModel& mo, const std::vector<int>& labels, double duration_s,
                                   double fps, std::uint64_t seed, const py::object& progress, bool beat_timing,
                                   const py::object& audio_samples, double sample_rate) {
    const Progress p = make_progress(progress);
    model::Generated g;
    std::vector<float> samples;
    int channels = 1;
    if (!audio_samples.is_none()) {
      const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(audio_samples);
      if (!a || (a.ndim() != 1 && a.ndim() != 2)) throw std::invalid_argument("audio_samples must be [n] or [n][channels]");
      channels = a.ndim() == 2 ? static_cast<int>(a.shape(1)) : 1;
      samples.assign(a.data(), a.data() + a.size());
    }
    {
      py::gil_scoped_release nogil;
      audio::FeatureTrack ft;
      const bool have_audio = !samples.empty();
      if (have_audio) {
        audio::FeatureConfig fc;
        fc.fps = mo.fps;
        ft = audio::compute_features_samples(samples.data(), samples.size() / static_cast<size_t>(channels), channels,
                                             sample_rate, fc, p.sub(0.0, 0.4));
      }
      g = model::generate_from_labels(mo, labels, duration_s, generate_options(fps, seed, beat_timing),
                                      have_audio ? p.sub(0.4, 1.0) : p, have_audio ? &ft : nullptr);
    }
    return generated_dict(g);
  }, py::arg("model"), py::arg("labels"), py::arg("duration_s") = 0.0, py::arg("fps") = 30.0, py::arg("seed") = 0,
        py::arg("progress") = py::none(), py::arg("beat_timing") = false, py::arg("audio_samples") = py::none(),
        py::arg("sample_rate") = 0.0,
        "Label track at the model rate (e.g. edited by an artist) -> gestures, skipping the speech model.\n"
        "beat_timing needs the speech: audio_samples [n] or [n][channels] at sample_rate.");
  m.def("train_model", [](const std::vector<std::pair<std::string, std::string>>& takes, int latent_dim, double fps,
                          int inducing_points, int iterations, const py::object& log, const py::object& progress,
                          const std::string& annotation, int early_stopping_poses) {
    std::vector<model::TakeSpec> specs;
    for (const auto& [bvh, audio_path] : takes) specs.push_back({bvh, audio_path});
    model::TrainOptions o;
    o.annotation.scheme = motion::parse_annotation_scheme(annotation);
    o.fps = fps;
    o.gpdm.latent_dim = latent_dim;
    o.gpdm.inducing_points = inducing_points;
    o.gpdm.max_iterations = iterations;
    o.gpdm_validation_poses = early_stopping_poses;
    const Progress p = make_progress(progress);
    std::function<void(const std::string&)> log_fn;
    if (!log.is_none()) {
      auto holder = std::shared_ptr<py::object>(new py::object(log), [](py::object* o2) {
        py::gil_scoped_acquire gil;
        delete o2;
      });
      log_fn = [holder](const std::string& line) {
        py::gil_scoped_acquire gil;
        (*holder)(line);
      };
    }
    std::shared_ptr<model::CoverbalModel> out;
    {
      py::gil_scoped_release nogil;
      out = std::make_shared<model::CoverbalModel>(model::train_model(specs, o, log_fn, p));
    }
    return out;
  }, py::arg("takes"), py::arg("latent_dim") = 9, py::arg("fps") = 15.0, py::arg("inducing_points") = 0,
        py::arg("iterations") = 300, py::arg("log") = py::none(), py::arg("progress") = py::none(),
        py::arg("annotation") = "wrist-height", py::arg("early_stopping_poses") = 0,
        "Trains a model from [(bvh, audio or '')] takes ('' = motion only); annotation: 'wrist-height' (the\n"
        "paper's labels) or 'activity' (rest / low / high wrist speed); early_stopping_poses N > 0: GPDM\n"
        "held-out early stopping on up to N poses between training frames (sources at >= 2x fps only).\n"
        "Runs without the GIL; progress may\n"
        "return False to cancel (raises Cancelled, nothing returned).");
}

}  // namespace

PYBIND11_MODULE(_coverbal, m) {
  m.doc() = "Coverbal native core: BVH I/O, speech features, CRF, GPDM, gesture synthesis";
  m.attr("__version__") = COVERBAL_VERSION;
  py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<Cancelled>(m, "Cancelled", PyExc_KeyboardInterrupt);
  (void)make_progress;
  bind_motion(m);
  bind_audio(m);
  bind_crf(m);
  bind_gp(m);
  bind_synth(m);
  bind_model(m);
}
