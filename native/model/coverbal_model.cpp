// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/coverbal_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/subsample.h"
#include "crf/serialize.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "synth/latent_model.h"
#include "synth/resample.h"

namespace coverbal::model {
namespace {

using json = nlohmann::json;

// Adapts the GPDM's second-order GP predictors to the synthesis interface.
class PredictorAdapter final : public synth::LatentPredictor {
 public:
  explicit PredictorAdapter(const gp::SecondOrderPredictor& p) : p_(p) {}
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override { return p_.predict(a, b); }

 private:
  const gp::SecondOrderPredictor& p_;
};

// Two skeletons can share a model when names, hierarchy and channel layout agree (offsets may differ
// slightly between takes of one actor; the first take's are used).
void check_same_skeleton(const motion::Skeleton& a, const motion::Skeleton& b, const std::string& file,
                         const std::string& first_file) {
  auto fail = [&](const std::string& what) {
    throw InputError(file, "skeleton differs from the first take (" + first_file + "): " + what);
  };
  if (a.joints.size() != b.joints.size()) fail(std::to_string(b.joints.size()) + " joints instead of " + std::to_string(a.joints.size()));
  for (size_t j = 0; j < a.joints.size(); ++j) {
    if (a.joints[j].name != b.joints[j].name) fail("joint " + std::to_string(j) + " is '" + b.joints[j].name + "', expected '" + a.joints[j].name + "'");
    if (a.joints[j].parent != b.joints[j].parent) fail("joint '" + a.joints[j].name + "' has another parent");
    if (a.joints[j].channels != b.joints[j].channels) fail("joint '" + a.joints[j].name + "' has other channels");
  }
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

json annotation_json(const motion::AnnotationConfig& a) {
  return {{"scheme", motion::annotation_scheme_name(a.scheme)},
          {"threshold", a.threshold},
          {"left_wrist", a.left_wrist},
          {"right_wrist", a.right_wrist},
          {"up_axis", a.up_axis},
          {"activity",
           {{"speed_thresholds", a.activity.speed_thresholds},
            {"smoothing_s", a.activity.smoothing_s},
            {"hysteresis", a.activity.hysteresis},
            {"min_run_s", a.activity.min_run_s},
            {"raised_is_active", a.activity.raised_is_active}}}};
}

// Models written before the activity scheme existed have no "scheme" key: they are wrist-height models.
motion::AnnotationConfig parse_annotation_json(const json& a) {
  motion::AnnotationConfig c;
  if (a.contains("scheme")) c.scheme = motion::parse_annotation_scheme(a.at("scheme").get<std::string>());
  c.threshold = a.at("threshold").get<double>();
  c.left_wrist = a.at("left_wrist").get<std::string>();
  c.right_wrist = a.at("right_wrist").get<std::string>();
  c.up_axis = a.at("up_axis").get<int>();
  if (a.contains("activity")) {
    const json& v = a.at("activity");
    c.activity.speed_thresholds = v.at("speed_thresholds").get<std::vector<double>>();
    c.activity.smoothing_s = v.at("smoothing_s").get<double>();
    c.activity.hysteresis = v.at("hysteresis").get<double>();
    c.activity.min_run_s = v.at("min_run_s").get<double>();
    c.activity.raised_is_active = v.at("raised_is_active").get<bool>();
  }
  c.check();
  return c;
}

std::map<std::string, Eigen::MatrixXd> prefixed(const Container& c, const std::string& prefix) {
  std::map<std::string, Eigen::MatrixXd> out;
  for (const auto& [name, t] : c.tensors)
    if (name.rfind(prefix, 0) == 0 && t.dtype == "F64") out[name] = c.matrix(name);
  return out;
}

json parse_meta_json(const Container& c, const std::string& key) {
  try {
    return json::parse(c.meta(key));
  } catch (const json::exception& e) {
    throw InputError(c.source(), "metadata '" + key + "' is not valid JSON (" + e.what() + ")");
  }
}

}  // namespace

const char* crf_input_name(CrfInput input) {
  switch (input) {
    case CrfInput::kNormalized: return "normalized";
    case CrfInput::kValues: return "values";
    case CrfInput::kValuesAndSpeaking: return "values+speaking";
    case CrfInput::kNormalizedAndSpeaking: return "normalized+speaking";
    case CrfInput::kRelativeAndSpeaking: return "relative+speaking";
  }
  return "?";
}

CrfInput parse_crf_input(const std::string& name) {
  for (CrfInput c : {CrfInput::kNormalized, CrfInput::kValues, CrfInput::kValuesAndSpeaking, CrfInput::kNormalizedAndSpeaking,
                     CrfInput::kRelativeAndSpeaking})
    if (name == crf_input_name(c)) return c;
  throw std::invalid_argument("unknown CRF input '" + name + "' (normalized, values, values+speaking, normalized+speaking, relative+speaking)");
}

Eigen::MatrixXd crf_input_matrix(const audio::FeatureTrack& features, CrfInput input) {
  switch (input) {
    case CrfInput::kNormalized: return features.normalized;
    case CrfInput::kValues: return features.values;
    case CrfInput::kRelativeAndSpeaking: {
      using FT = audio::FeatureTrack;
      Eigen::MatrixXd x(features.values.rows(), features.values.cols() + 1);
      x.leftCols(features.values.cols()) = features.values;
      std::vector<double> f0, energy;
      for (Eigen::Index t = 0; t < x.rows(); ++t) {
        if (!features.speaking[static_cast<size_t>(t)]) continue;
        energy.push_back(x(t, FT::kEnergy));
        if (x(t, FT::kF0) > 0) f0.push_back(std::log2(x(t, FT::kF0)));
      }
      auto median = [](std::vector<double>& v) {
        if (v.empty()) return 0.0;
        std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
        return v[v.size() / 2];
      };
      const double f0_ref = median(f0), energy_ref = median(energy);
      for (Eigen::Index t = 0; t < x.rows(); ++t) {
        const bool speaking = features.speaking[static_cast<size_t>(t)] != 0;
        if (x(t, FT::kF0) > 0) x(t, FT::kF0) = 12.0 * (std::log2(x(t, FT::kF0)) - f0_ref);
        if (speaking) x(t, FT::kEnergy) -= energy_ref;
        x(t, x.cols() - 1) = speaking ? 1.0 : 0.0;
      }
      return x;
    }
    case CrfInput::kValuesAndSpeaking:
    case CrfInput::kNormalizedAndSpeaking: {
      const Eigen::MatrixXd& base = input == CrfInput::kValuesAndSpeaking ? features.values : features.normalized;
      Eigen::MatrixXd x(base.rows(), base.cols() + 1);
      x.leftCols(base.cols()) = base;
      for (Eigen::Index t = 0; t < x.rows(); ++t) x(t, x.cols() - 1) = features.speaking[static_cast<size_t>(t)] ? 1.0 : 0.0;
      return x;
    }
  }
  throw std::invalid_argument("crf_input_matrix: bad input kind");
}

motion::PoseLayout CoverbalModel::layout() const {
  motion::PoseVectorConfig cfg;
  cfg.joints = pose_joints;
  return motion::make_pose_layout(base.skeleton, cfg, "model");
}

Container CoverbalModel::to_container() const {
  Container c;
  c.metadata["coverbal.format"] = "coverbal-model";
  c.metadata["coverbal.format_version"] = std::to_string(kModelFormatVersion);
  c.metadata["coverbal.tool_version"] = COVERBAL_VERSION;
  c.metadata["skeleton.bvh"] = motion::format_bvh(base, 9);
  c.metadata["pose_joints"] = json(pose_joints).dump();
  c.metadata["fps"] = json(fps).dump();
  c.metadata["annotation"] = annotation_json(annotation).dump();
  c.metadata["label_names"] = json(label_names).dump();
  c.metadata["provenance"] = provenance_json;
  c.metadata["speech.present"] = has_speech_model ? "true" : "false";
  c.metadata["speech.input"] = crf_input_name(crf_input);
  for (const auto& [k, v] : gpdm.arrays()) c.put(k, v);  // keys are prefixed "gpdm."
  for (const auto& [k, v] : forward.arrays("forward.")) c.put(k, v);
  for (const auto& [k, v] : backward.arrays("backward.")) c.put(k, v);
  std::vector<int> sl, ss, sst, sln;
  for (const auto& s : segments.segments) {
    sl.push_back(s.label);
    ss.push_back(s.sequence);
    sst.push_back(s.start);
    sln.push_back(s.length);
  }
  c.put("segments.label", sl);
  c.put("segments.sequence", ss);
  c.put("segments.start", sst);
  c.put("segments.length", sln);
  c.put("frames.label", frame_labels);
  c.put("frames.sequence", frame_sequence);
  if (has_speech_model) {
    const crf::CrfArrays ca = crf::to_arrays(crf);
    for (const auto& [k, v] : ca.arrays) c.put("crf." + k, v);
    c.metadata["crf.config"] = ca.config_json;
  }
  return c;
}

CoverbalModel CoverbalModel::from_container(const Container& c) {
  const std::string& src = c.source();
  auto fmt = c.metadata.find("coverbal.format");
  if (fmt == c.metadata.end() || fmt->second != "coverbal-model")
    throw InputError(src, "not a Coverbal model (a safetensors file without coverbal.format = coverbal-model)");
  const std::string& ver = c.meta("coverbal.format_version");
  if (ver != std::to_string(kModelFormatVersion))
    throw InputError(src, "model format version " + ver + " is not supported by this Coverbal (" COVERBAL_VERSION
                              ", reads version " + std::to_string(kModelFormatVersion) + "); retrain the model or update Coverbal");
  CoverbalModel m;
  try {
    m.base = motion::parse_bvh(c.meta("skeleton.bvh"), src + " (skeleton)");
    if (m.base.frames() != 1) throw InputError(src, "skeleton must hold exactly one base frame");
    m.pose_joints = parse_meta_json(c, "pose_joints").get<std::vector<std::string>>();
    m.fps = parse_meta_json(c, "fps").get<double>();
    m.annotation = parse_annotation_json(parse_meta_json(c, "annotation"));
    m.label_names = parse_meta_json(c, "label_names").get<std::vector<std::string>>();
    if (static_cast<int>(m.label_names.size()) != m.annotation.label_count())
      throw InputError(src, "the model has " + std::to_string(m.label_names.size()) + " label names but its " +
                                motion::annotation_scheme_name(m.annotation.scheme) + " annotation has " +
                                std::to_string(m.annotation.label_count()) + " labels");
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("model annotation settings are invalid (") + e.what() + ")");
  } catch (const json::exception& e) {
    throw InputError(src, std::string("model metadata is inconsistent (") + e.what() + ")");
  }
  m.provenance_json = c.meta("provenance");
  m.has_speech_model = c.meta("speech.present") == "true";
  try {
    m.crf_input = parse_crf_input(c.meta("speech.input"));
  } catch (const std::invalid_argument& e) {
    throw InputError(src, e.what());
  }
  try {
    m.gpdm = gp::GpdmModel::from_arrays(prefixed(c, "gpdm."));
    m.forward = gp::SecondOrderPredictor::from_arrays(prefixed(c, "forward."), "forward.");
    m.backward = gp::SecondOrderPredictor::from_arrays(prefixed(c, "backward."), "backward.");
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("motion model is inconsistent: ") + e.what());
  }
  const auto sl = c.ints("segments.label"), ss = c.ints("segments.sequence"), sst = c.ints("segments.start"),
             sln = c.ints("segments.length");
  if (ss.size() != sl.size() || sst.size() != sl.size() || sln.size() != sl.size())
    throw InputError(src, "segment table arrays differ in length");
  m.segments.latent = m.gpdm.X;
  for (size_t i = 0; i < sl.size(); ++i) m.segments.segments.push_back({sl[i], ss[i], sst[i], sln[i]});
  try {
    m.segments.check();
  } catch (const std::invalid_argument& e) {
    throw InputError(src, std::string("segment table is inconsistent: ") + e.what());
  }
  m.frame_labels = c.ints("frames.label");
  m.frame_sequence = c.ints("frames.sequence");
  const int K = static_cast<int>(m.label_names.size());
  for (const auto& s : m.segments.segments)
    if (s.label < 0 || s.label >= K) throw InputError(src, "segment label outside the model's labels");
  const motion::PoseLayout layout = m.layout();
  if (layout.dimension() != m.gpdm.pose_dim())
    throw InputError(src, "pose dimension of the GPDM (" + std::to_string(m.gpdm.pose_dim()) + ") does not match the skeleton (" +
                              std::to_string(layout.dimension()) + ")");
  if (m.has_speech_model) {
    crf::CrfArrays ca;
    for (const auto& [name, t] : c.tensors)
      if (name.rfind("crf.", 0) == 0) ca.arrays[name.substr(4)] = c.matrix(name);
    ca.config_json = c.meta("crf.config");
    m.crf = crf::from_arrays(ca, src);
    if (m.crf.label_names != m.label_names) throw InputError(src, "CRF labels differ from the motion model's labels");
  }
  return m;
}

void CoverbalModel::save(const std::string& path) const { to_container().save(path); }

CoverbalModel CoverbalModel::load(const std::string& path) { return from_container(Container::load(path)); }

// ---------------------------------------------------------------------------------------------------------

CoverbalModel train_model(const std::vector<TakeSpec>& takes, const TrainOptions& options,
                          const std::function<void(const std::string&)>& log, const Progress& progress) {
  using Clock = std::chrono::steady_clock;
  const auto t_start = Clock::now();
  auto say = [&](const std::string& s) {
    if (log) log(s);
  };
  auto seconds_since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  if (takes.empty()) throw std::invalid_argument("train: no takes given");
  if (!(options.fps > 0)) throw std::invalid_argument("train: fps must be positive");
  const bool train_motion = options.keep_motion_from == nullptr;
  const bool train_speech = options.keep_speech_from == nullptr;
  if (!train_motion && !train_speech) throw std::invalid_argument("train: nothing to train (both halves kept)");

  CoverbalModel model;
  model.fps = options.fps;
  options.annotation.check();
  model.annotation = options.annotation;
  model.label_names = motion::label_names(options.annotation);
  model.crf_input = options.crf_input;
  if (!train_motion) {
    const CoverbalModel& k = *options.keep_motion_from;
    model.base = k.base;
    model.pose_joints = k.pose_joints;
    model.fps = k.fps;
    model.annotation = k.annotation;
    model.label_names = k.label_names;
    model.gpdm = k.gpdm;
    model.forward = k.forward;
    model.backward = k.backward;
    model.segments = k.segments;
    model.frame_labels = k.frame_labels;
    model.frame_sequence = k.frame_sequence;
  }

  json files = json::array();
  std::vector<Eigen::MatrixXd> crf_features;
  std::vector<std::vector<int>> crf_labels;
  std::vector<Eigen::MatrixXd> poses;
  std::vector<int> frame_labels, frame_sequence, seq_lengths;
  std::vector<Eigen::RowVectorXd> between;  // held-out poses for GPDM early stopping
  motion::PoseLayout layout;
  std::string first_bvh;
  audio::FeatureConfig fcfg = options.features;
  fcfg.fps = model.fps;
  const Progress reading = progress.sub(0.0, 0.15);
  for (size_t i = 0; i < takes.size(); ++i) {
    const TakeSpec& take = takes[i];
    reading.update(static_cast<double>(i) / takes.size(), "reading " + take.bvh);
    const motion::Motion source = motion::read_bvh(take.bvh);
    motion::Motion m = motion::resample(source, model.fps);
    if (m.frames() < 3) throw InputError(take.bvh, "take is too short to learn from (" + std::to_string(m.frames()) + " frames at the model rate)");
    if (model.base.skeleton.joints.empty()) {
      model.base.skeleton = m.skeleton;
      model.base.frame_time = 1.0 / model.fps;
      model.base.channels = m.channels.topRows(1);
      first_bvh = take.bvh;
    } else {
      check_same_skeleton(model.base.skeleton, m.skeleton, take.bvh, first_bvh.empty() ? "the kept motion model" : first_bvh);
    }
    if (layout.joints.empty()) {
      if (train_motion) {
        layout = motion::make_pose_layout(model.base.skeleton, options.pose, take.bvh);
        for (int j : layout.joints) model.pose_joints.push_back(model.base.skeleton.joints[static_cast<size_t>(j)].name);
      } else {
        layout = model.layout();
      }
    }
    const motion::Annotation ann = motion::annotate(m, model.annotation, take.bvh);
    json entry = {{"bvh", take.bvh}, {"bvh_sha256", sha256_file(take.bvh)}, {"frames", m.frames()}};
    if (train_motion) {
      poses.push_back(motion::to_pose_vectors(m.skeleton, motion::decode(m), layout));
      frame_labels.insert(frame_labels.end(), ann.labels.begin(), ann.labels.end());
      frame_sequence.insert(frame_sequence.end(), static_cast<size_t>(m.frames()), static_cast<int>(i));
      seq_lengths.push_back(m.frames());
      if (options.gpdm_validation_poses > 0) {
        // Odd frames at twice the rate lie half-way between training frames (time 0 is frame 0 in both).
        // They are unseen mocap only when the source has frames there; from a slower source they would
        // be interpolations of training frames and say nothing about overfitting, so such takes give none.
        if (source.frame_time > 1.0 / (2 * model.fps) * (1 + 1e-6)) {
          say("gpdm: " + take.bvh + " is below twice the model rate (" + std::to_string(1.0 / source.frame_time) +
              " fps): no held-out poses from it");
        } else {
          const motion::Motion twice = motion::resample(source, 2 * model.fps);
          const Eigen::MatrixXd y2 = motion::to_pose_vectors(twice.skeleton, motion::decode(twice), layout);
          for (Eigen::Index r = 1; r < y2.rows() && r < 2 * m.frames() - 1; r += 2) between.push_back(y2.row(r));
        }
      }
    }
    if (!take.audio.empty() && train_speech) {
      const audio::FeatureTrack ft = audio::compute_features_file(take.audio, fcfg);
      const Eigen::Index T = std::min<Eigen::Index>(ft.values.rows(), m.frames());
      const double mismatch = std::abs(ft.duration_s - m.duration());
      if (mismatch > 1.0)
        throw InputError(take.audio, "audio is " + std::to_string(ft.duration_s) + " s but its motion " + take.bvh + " is " +
                                         std::to_string(m.duration()) + " s; takes must be aligned");
      crf_features.push_back(crf_input_matrix(ft, model.crf_input).topRows(T));
      crf_labels.emplace_back(ann.labels.begin(), ann.labels.begin() + T);
      entry["audio"] = take.audio;
      entry["audio_sha256"] = sha256_file(take.audio);
      entry["audio_seconds"] = ft.duration_s;
    }
    files.push_back(entry);
    say("read " + take.bvh + (take.audio.empty() ? "" : " + " + take.audio) + ": " + std::to_string(m.frames()) + " frames");
  }

  json timings;
  if (train_motion) {
    Eigen::Index N = 0;
    for (const auto& y : poses) N += y.rows();
    Eigen::MatrixXd Y(N, layout.dimension());
    Eigen::Index row = 0;
    for (const auto& y : poses) {
      Y.middleRows(row, y.rows()) = y;
      row += y.rows();
    }
    const auto t0 = Clock::now();
    say("gpdm: " + std::to_string(N) + " frames, D = " + std::to_string(Y.cols()) + ", Q = " +
        std::to_string(options.gpdm.latent_dim) + (options.gpdm.inducing_points > 0 ? ", sparse M = " + std::to_string(options.gpdm.inducing_points) : ", dense"));
    Eigen::MatrixXd validation;
    if (!between.empty()) {
      const auto count = std::min<Eigen::Index>(options.gpdm_validation_poses, static_cast<Eigen::Index>(between.size()));
      const std::vector<Eigen::Index> picked = evenly_spaced_indices(static_cast<Eigen::Index>(between.size()), count);
      validation.resize(count, Y.cols());
      for (Eigen::Index j = 0; j < count; ++j) validation.row(j) = between[static_cast<size_t>(picked[static_cast<size_t>(j)])];
      say("gpdm: early stopping on " + std::to_string(count) + " held-out poses between training frames");
    } else if (options.gpdm_validation_poses > 0) {
      say("gpdm: early stopping is off: no take has frames between the model's frames");
    }
    gp::GpdmTrainingReport report;
    model.gpdm = gp::GpdmModel::train(
        Y, seq_lengths, options.gpdm,
        [&](const optim::IterationLog& it) {
          std::ostringstream os;
          os << "gpdm: iteration " << it.iteration << " objective " << it.value << " |g| " << it.gradient_norm << " "
             << it.seconds << " s";
          say(os.str());
          return true;
        },
        progress.sub(0.15, 0.8), &report, validation);
    if (report.cancelled) throw Cancelled();
    timings["gpdm_seconds"] = seconds_since(t0);
    timings["gpdm_iterations"] = report.iterations;
    timings["gpdm_stop"] = report.stop_reason;
    if (!report.validation.empty()) {
      timings["gpdm_best_iteration"] = report.best_validation_iteration;
      timings["gpdm_validation_rms"] = report.best_validation_rms;
      timings["gpdm_validation_poses"] = validation.rows();
      timings["gpdm_early_stopped"] = report.early_stopped;
      say("gpdm: " + report.stop_reason + ", held-out rms " + std::to_string(report.best_validation_rms));
    }
    const auto t1 = Clock::now();
    model.forward = gp::SecondOrderPredictor::train(model.gpdm.X, seq_lengths, gp::PredictorDirection::kForward,
                                                    options.predictors, progress.sub(0.8, 0.85));
    model.backward = gp::SecondOrderPredictor::train(model.gpdm.X, seq_lengths, gp::PredictorDirection::kBackward,
                                                     options.predictors, progress.sub(0.85, 0.9));
    timings["predictor_seconds"] = seconds_since(t1);
    model.segments = synth::build_segment_table(model.gpdm.X, frame_labels, frame_sequence);
    model.frame_labels = frame_labels;
    model.frame_sequence = frame_sequence;
    say("segments: " + std::to_string(model.segments.segments.size()));
  }

  if (train_speech) {
    if (crf_features.empty()) {
      say("crf: no takes with audio; the model has no speech model (generate needs --labels-in)");
    } else {
      const auto t0 = Clock::now();
      crf::TrainResult r = crf::train_crf(
          crf_features, crf_labels, model.label_names, options.crf,
          [&](const crf::TrainingLogEntry& e) {
            std::ostringstream os;
            os << "crf: iteration " << e.iteration << " loss " << e.loss << " |g| " << e.gradient_norm << " " << e.seconds << " s";
            say(os.str());
          },
          progress.sub(0.9, 1.0));
      if (r.cancelled) throw Cancelled();
      model.crf = std::move(r.model);
      model.has_speech_model = true;
      timings["crf_seconds"] = seconds_since(t0);
      timings["crf_iterations"] = static_cast<int>(r.log.size());
    }
  } else {
    model.crf = options.keep_speech_from->crf;
    model.has_speech_model = options.keep_speech_from->has_speech_model;
    model.crf_input = options.keep_speech_from->crf_input;
    if (model.has_speech_model && model.crf.label_names != model.label_names)
      throw std::invalid_argument("train: the kept speech model's labels differ from the motion model's labels");
  }
  timings["total_seconds"] = seconds_since(t_start);
  json prov = {{"tool", "coverbal " COVERBAL_VERSION},
               {"date", iso_now()},
               {"files", files},
               {"fps", model.fps},
               {"latent_dim", options.gpdm.latent_dim},
               {"inducing_points", options.gpdm.inducing_points},
               {"annotation", annotation_json(model.annotation)},
               {"motion_from", train_motion ? json("trained") : json::parse(options.keep_motion_from->provenance_json)},
               {"speech_from", train_speech ? json("trained") : json::parse(options.keep_speech_from->provenance_json)},
               {"timings", timings}};
  model.provenance_json = prov.dump();
  progress.update(1.0, "done");
  return model;
}

// ---------------------------------------------------------------------------------------------------------

crf::Prediction predict_labels(const CoverbalModel& model, const audio::FeatureTrack& features) {
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): pass a label track instead");
  if (features.values.rows() == 0) throw std::invalid_argument("no audio frames to label");
  return model.crf.predict(crf_input_matrix(features, model.crf_input));
}

Eigen::VectorXd speech_drive(const audio::FeatureTrack& features, long frames) {
  if (frames < 0) throw std::invalid_argument("speech_drive: negative frame count");
  const Eigen::VectorXd& l = features.loudness_db;
  Eigen::VectorXd drive = Eigen::VectorXd::Zero(frames);
  if (l.size() == 0 || frames == 0) return drive;
  std::vector<double> sorted(l.data(), l.data() + l.size());
  const size_t q95 = std::min(sorted.size() - 1, static_cast<size_t>(0.95 * static_cast<double>(sorted.size())));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(q95), sorted.end());
  const double floor_db = sorted[q95] - 40.0;
  const Eigen::Index n = l.size();
  const int half = std::max(0, static_cast<int>(std::floor(0.2 * features.fps / 2)));  // 15 fps: 3 frames
  for (long t = 0; t < frames; ++t) {
    const Eigen::Index c = std::min<Eigen::Index>(t, n - 1);
    const Eigen::Index a = std::max<Eigen::Index>(c - half, 0), b = std::min<Eigen::Index>(c + half, n - 1);
    double sum = 0;
    for (Eigen::Index k = a; k <= b; ++k) sum += std::max(l(k), floor_db);
    drive(t) = sum / static_cast<double>(b - a + 1);
  }
  return drive;
}

Eigen::VectorXd training_wrist_speed(const CoverbalModel& model) {
  const Eigen::MatrixXd& fitted = model.gpdm.fitted;
  Eigen::VectorXd speed(fitted.rows());
  const motion::PoseLayout layout = model.layout();
  const motion::LocalPose base = motion::decode(model.base);
  motion::AnnotationConfig annotation = model.annotation;
  annotation.scheme = motion::AnnotationScheme::kWristHeight;  // only the speed track is wanted
  Eigen::Index row = 0;
  for (int length : model.gpdm.sequence_lengths) {
    motion::Motion m;
    m.skeleton = model.base.skeleton;
    m.frame_time = 1.0 / model.fps;
    const motion::Motion::RowMatrix Y = fitted.middleRows(row, length);
    m.channels = motion::encode(m.skeleton, motion::from_pose_vectors(m.skeleton, Y, layout, base));
    speed.segment(row, length) = motion::annotate(m, annotation, "the model's training motion").wrist_speed;
    row += length;
  }
  if (row != fitted.rows()) throw std::invalid_argument("training_wrist_speed: sequence lengths do not cover the model's frames");
  return speed;
}

Generated generate_from_labels(const CoverbalModel& model, const std::vector<int>& labels, double duration_s,
                               const GenerateOptions& options, const Progress& progress,
                               const audio::FeatureTrack* features) {
  if (!(options.fps > 0) || !std::isfinite(options.fps)) throw std::invalid_argument("generate: fps must be positive");
  if (labels.empty()) throw std::invalid_argument("generate: the label track is empty");
  const int K = static_cast<int>(model.label_names.size());
  for (size_t t = 0; t < labels.size(); ++t)
    if (labels[t] < 0 || labels[t] >= K)
      throw std::invalid_argument("generate: label " + std::to_string(labels[t]) + " at frame " + std::to_string(t) +
                                  " is not one of the model's " + std::to_string(K) + " labels");
  Generated g;
  g.labels = labels;
  g.duration_s = duration_s > 0 ? duration_s : labels.size() / model.fps;
  const PredictorAdapter f(model.forward), b(model.backward);
  synth::BeatTarget beat;
  if (options.synthesis.beat_timing) {
    if (!features) throw std::invalid_argument("generate: beat timing needs the speech (audio) the labels belong to");
    if (std::abs(features->fps - model.fps) > 1e-9)
      throw std::invalid_argument("generate: speech features are at " + std::to_string(features->fps) +
                                  " fps, the model runs at " + std::to_string(model.fps));
    beat.drive = speech_drive(*features, static_cast<long>(labels.size()));
    beat.training_speed = training_wrist_speed(model);
  }
  g.synthesis = synth::synthesize(labels, model.segments, f, b, options.synthesis, progress.sub(0.0, 0.8),
                                  options.synthesis.beat_timing ? &beat : nullptr);
  g.latent = g.synthesis.latent;
  const long frames_out = std::max(1L, std::lround(g.duration_s * options.fps));
  const Eigen::MatrixXd latent_out = synth::resample_latent(g.latent, model.fps, options.fps, frames_out);
  progress.update(0.85, "decoding poses");
  const motion::Motion::RowMatrix Y = model.gpdm.predict_mean(latent_out);
  const motion::LocalPose lp =
      motion::from_pose_vectors(model.base.skeleton, Y, model.layout(), motion::decode(model.base));
  g.motion.skeleton = model.base.skeleton;
  g.motion.frame_time = 1.0 / options.fps;
  g.motion.channels = motion::encode(model.base.skeleton, lp);
  progress.update(1.0, "done");
  return g;
}

Generated generate_from_features(const CoverbalModel& model, const audio::FeatureTrack& features,
                                 const GenerateOptions& options, const Progress& progress) {
  progress.update(0.0, "labelling speech");
  crf::Prediction p = predict_labels(model, features);
  Generated g = generate_from_labels(model, p.labels, features.duration_s, options, progress.sub(0.1, 1.0), &features);
  g.marginals = p.marginals;
  g.speaking = features.speaking;
  return g;
}

}  // namespace coverbal::model
