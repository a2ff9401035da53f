// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>

#include "common/error.h"
#include "common/subsample.h"
#include "model/container.h"
#include "model/json_io.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "synth/segments.h"

namespace coverbal::model {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

void say(const LogFn& log, const std::string& line) {
  if (log) log(line);
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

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

Eigen::MatrixXd stack_rows(const std::vector<Eigen::MatrixXd>& blocks, Eigen::Index cols) {
  Eigen::Index n = 0;
  for (const auto& b : blocks) n += b.rows();
  Eigen::MatrixXd out(n, cols);
  Eigen::Index row = 0;
  for (const auto& b : blocks) {
    out.middleRows(row, b.rows()) = b;
    row += b.rows();
  }
  return out;
}

}  // namespace

namespace {

// read_takes' steps, one take at a time.

// The take's motion as read and at the model rate (InputError naming it when too short to learn from).
std::pair<motion::Motion, motion::Motion> read_motion(const TakeSpec& take, double fps) {
  motion::Motion source = motion::read_bvh(take.bvh);
  motion::Motion m = motion::resample(source, fps);
  if (m.frames() < 3)
    throw InputError(take.bvh, "take is too short to learn from (" + std::to_string(m.frames()) + " frames at the model rate)");
  return {std::move(source), std::move(m)};
}

// The first take gives the skeleton and the base frame (unless a kept motion half did); later ones must match it.
void adopt_skeleton(TrainingData& data, const motion::Motion& m, double fps, const std::string& bvh,
                    std::string& first_bvh) {
  if (data.base.skeleton.joints.empty()) {
    data.base.skeleton = m.skeleton;
    data.base.frame_time = 1.0 / fps;
    data.base.channels = m.channels.topRows(1);
    first_bvh = bvh;
  } else {
    check_same_skeleton(data.base.skeleton, m.skeleton, bvh, first_bvh.empty() ? "the kept motion model" : first_bvh);
  }
}

// The pose layout, made from the skeleton by the first take when no kept motion half set it.
void ensure_layout(TrainingData& data, motion::PoseLayout& layout, const TrainOptions& options, const std::string& bvh) {
  if (layout.joints.empty()) {
    layout = motion::make_pose_layout(data.base.skeleton, options.pose, bvh);
    for (int j : layout.joints) data.pose_joints.push_back(data.base.skeleton.joints[static_cast<size_t>(j)].name);
  }
  data.pose_up_axis = layout.up_axis;
  data.pose_forward_axis = layout.forward_axis;
}

// The take's frames for the motion model: poses, labels, take index, sequence length.
void add_motion(TrainingData& data, std::vector<Eigen::MatrixXd>& poses, const motion::Motion& m,
                const motion::PoseLayout& layout, const motion::Annotation& ann, int take) {
  poses.push_back(motion::to_pose_vectors(m.skeleton, motion::decode(m), layout));
  data.frame_labels.insert(data.frame_labels.end(), ann.labels.begin(), ann.labels.end());
  data.frame_sequence.insert(data.frame_sequence.end(), static_cast<size_t>(m.frames()), take);
  data.sequence_lengths.push_back(m.frames());
}

// Held-out poses for GPDM early stopping: odd frames at twice the rate lie half-way between training frames (time
// 0 is frame 0 in both). They are unseen mocap only when the source has frames there; from a slower source they
// would be interpolations of training frames and say nothing about overfitting, so such takes give none.
void add_held_out_poses(std::vector<Eigen::RowVectorXd>& between, const motion::Motion& source,
                        const motion::Motion& m, const motion::PoseLayout& layout, double fps, const std::string& bvh,
                        const LogFn& log) {
  if (source.frame_time > 1.0 / (2 * fps) * (1 + 1e-6)) {
    say(log, "gpdm: " + bvh + " is below twice the model rate (" + std::to_string(1.0 / source.frame_time) +
                 " fps): no held-out poses from it");
    return;
  }
  const motion::Motion twice = motion::resample(source, 2 * fps);
  const Eigen::MatrixXd y2 = motion::to_pose_vectors(twice.skeleton, motion::decode(twice), layout);
  for (Eigen::Index r = 1; r < y2.rows() && r < 2 * m.frames() - 1; r += 2) between.push_back(y2.row(r));
}

// The take's speech for the CRF, aligned with its labels (InputError when audio and motion differ by over 1 s).
// Returns the features (for provenance) and the frames both cover.
std::pair<audio::FeatureTrack, Eigen::Index> add_speech(TrainingData& data, const TakeSpec& take,
                                                        const motion::Motion& m, const motion::Annotation& ann,
                                                        const audio::FeatureConfig& fcfg, CrfInput crf_input) {
  audio::FeatureTrack ft = audio::compute_features_file(take.audio, fcfg);
  const Eigen::Index T = std::min<Eigen::Index>(ft.values.rows(), m.frames());
  if (std::abs(ft.duration_s - m.duration()) > 1.0)
    throw InputError(take.audio, "audio is " + std::to_string(ft.duration_s) + " s but its motion " + take.bvh + " is " +
                                     std::to_string(m.duration()) + " s; takes must be aligned");
  data.crf_inputs.push_back(crf_input_matrix(ft, crf_input).topRows(T));
  data.crf_labels.emplace_back(ann.labels.begin(), ann.labels.begin() + T);
  return {std::move(ft), T};
}

// Degraded copies of the take's speech (options.augment), each with the take's labels over its first T frames.
void add_augmented_speech(TrainingData& data, const TakeSpec& take, size_t take_index, const motion::Annotation& ann,
                          Eigen::Index T, const audio::FeatureConfig& fcfg, const TrainOptions& options,
                          CrfInput crf_input, const LogFn& log, const Progress& progress) {
  const auto speech = audio::open_file_source(take.audio, fcfg.analysis_rate);
  const std::vector<float> clean = audio::read_all(*speech);
  const auto& copies = options.augment.copies;
  const double cn = static_cast<double>(copies.size());
  for (size_t c = 0; c < copies.size(); ++c) {
    progress.update(static_cast<double>(c) / cn, "augmenting " + take.audio + ": " + copies[c].name());
    const std::vector<float> y = audio::degrade(clean, fcfg.analysis_rate, copies[c],
                                                audio::copy_seed(options.augment.seed, take_index, c));
    audio::FeatureConfig ccfg = fcfg;
    ccfg.fps = fcfg.fps * copies[c].time_scale();
    const audio::FeatureTrack ct = audio::compute_features_samples(
        y.data(), y.size(), 1, fcfg.analysis_rate, ccfg, progress.sub(static_cast<double>(c) / cn, (c + 1.0) / cn),
        take.audio + " (" + copies[c].name() + ")");
    const Eigen::Index Tc = std::min<Eigen::Index>(ct.values.rows(), T);
    data.crf_inputs.push_back(crf_input_matrix(ct, crf_input).topRows(Tc));
    data.crf_labels.emplace_back(ann.labels.begin(), ann.labels.begin() + Tc);
    ++data.augmented_sequences;
  }
  say(log, "augment: " + take.audio + " also seen as " + options.augment.spec());
}

// The motion model's data once every take is read: stacked poses, and the held-out poses spread evenly.
void finish_motion(TrainingData& data, const std::vector<Eigen::MatrixXd>& poses,
                   const std::vector<Eigen::RowVectorXd>& between, const motion::PoseLayout& layout,
                   const TrainOptions& options, const LogFn& log) {
  data.poses = stack_rows(poses, layout.dimension());
  if (!between.empty()) {
    const auto count = std::min<Eigen::Index>(options.gpdm_validation_poses, static_cast<Eigen::Index>(between.size()));
    const std::vector<Eigen::Index> picked = evenly_spaced_indices(static_cast<Eigen::Index>(between.size()), count);
    data.held_out_poses.resize(count, layout.dimension());
    for (Eigen::Index j = 0; j < count; ++j)
      data.held_out_poses.row(j) = between[static_cast<size_t>(picked[static_cast<size_t>(j)])];
    say(log, "gpdm: early stopping on " + std::to_string(count) + " held-out poses between training frames");
  } else if (options.gpdm_validation_poses > 0) {
    say(log, "gpdm: early stopping is off: no take has frames between the model's frames");
  }
}

}  // namespace

TrainingData read_takes(const std::vector<TakeSpec>& takes, const TrainOptions& options, const CoverbalModel& model,
                        const LogFn& log, const Progress& progress) {
  const bool fit_motion = options.keep_motion_from == nullptr;
  const bool fit_speech = options.keep_speech_from == nullptr;
  TrainingData data;
  data.base = model.base;  // the kept motion half's skeleton, or empty
  motion::PoseLayout layout;
  if (!fit_motion) {
    layout = model.layout();
    data.pose_joints = model.pose_joints;
  }
  std::string first_bvh;
  audio::FeatureConfig fcfg = options.features;
  fcfg.fps = model.fps;
  std::vector<Eigen::MatrixXd> poses;
  std::vector<Eigen::RowVectorXd> between;  // held-out poses for GPDM early stopping
  const double n = static_cast<double>(takes.size());
  for (size_t i = 0; i < takes.size(); ++i) {
    const TakeSpec& take = takes[i];
    progress.update(static_cast<double>(i) / n, "reading " + take.bvh);
    const auto [source, m] = read_motion(take, model.fps);
    adopt_skeleton(data, m, model.fps, take.bvh, first_bvh);
    ensure_layout(data, layout, options, take.bvh);
    const motion::Annotation ann = motion::annotate(m, model.annotation, take.bvh);
    json entry = {{"bvh", take.bvh}, {"bvh_sha256", sha256_file(take.bvh)}, {"frames", m.frames()}};
    if (fit_motion) {
      add_motion(data, poses, m, layout, ann, static_cast<int>(i));
      if (options.gpdm_validation_poses > 0) add_held_out_poses(between, source, m, layout, model.fps, take.bvh, log);
    }
    if (!take.audio.empty() && fit_speech) {
      const auto [ft, T] = add_speech(data, take, m, ann, fcfg, model.crf_input);
      if (!options.augment.empty())
        add_augmented_speech(data, take, i, ann, T, fcfg, options, model.crf_input, log,
                             progress.sub(static_cast<double>(i) / n, (i + 1.0) / n));
      entry["audio"] = take.audio;
      entry["audio_sha256"] = sha256_file(take.audio);
      entry["audio_seconds"] = ft.duration_s;
    }
    data.files.push_back(entry);
    say(log, "read " + take.bvh + (take.audio.empty() ? "" : " + " + take.audio) + ": " + std::to_string(m.frames()) + " frames");
  }
  if (fit_motion) finish_motion(data, poses, between, layout, options, log);
  progress.update(1.0, "takes read");
  return data;
}

void train_motion(const TrainingData& data, const TrainOptions& options, CoverbalModel& model, json& timings,
                  const LogFn& log, const Progress& progress) {
  const Eigen::MatrixXd& Y = data.poses;
  gp::GpdmConfig gpdm = options.gpdm;
  gpdm.inducing_points = gpdm.resolved_inducing_points(static_cast<long>(Y.rows()));
  const auto t0 = Clock::now();
  say(log, "gpdm: " + std::to_string(Y.rows()) + " frames, D = " + std::to_string(Y.cols()) + ", Q = " +
               std::to_string(gpdm.latent_dim) +
               (gpdm.inducing_points > 0 ? ", sparse M = " + std::to_string(gpdm.inducing_points) : ", dense") +
               (options.gpdm.inducing_points == gp::GpdmConfig::kAutomaticSize ? " (by size)" : ""));
  gp::GpdmTrainingReport report;
  model.gpdm = gp::train_gpdm(
      Y, data.sequence_lengths, gpdm,
      [&](const optim::IterationLog& it) {
        std::ostringstream os;
        os << "gpdm: iteration " << it.iteration << " objective " << it.value << " |g| " << it.gradient_norm << " "
           << it.seconds << " s";
        say(log, os.str());
        return true;
      },
      progress.sub(0.0, 0.87), &report, data.held_out_poses);
  if (report.cancelled) throw Cancelled();
  timings["gpdm_seconds"] = seconds_since(t0);
  timings["gpdm_iterations"] = report.iterations;
  timings["gpdm_stop"] = report.stop_reason;
  timings["gpdm_inducing_points"] = gpdm.inducing_points;
  if (!report.validation.empty()) {
    timings["gpdm_best_iteration"] = report.best_validation_iteration;
    timings["gpdm_validation_rms"] = report.best_validation_rms;
    timings["gpdm_validation_poses"] = data.held_out_poses.rows();
    timings["gpdm_early_stopped"] = report.early_stopped;
    say(log, "gpdm: " + report.stop_reason + ", held-out rms " + std::to_string(report.best_validation_rms));
  }
  const auto t1 = Clock::now();
  model.forward = gp::SecondOrderPredictor::train(model.gpdm.X, data.sequence_lengths, gp::PredictorDirection::kForward,
                                                  options.predictors, progress.sub(0.87, 0.93));
  model.backward = gp::SecondOrderPredictor::train(model.gpdm.X, data.sequence_lengths, gp::PredictorDirection::kBackward,
                                                   options.predictors, progress.sub(0.93, 1.0));
  timings["predictor_seconds"] = seconds_since(t1);
  model.base = data.base;
  model.pose_joints = data.pose_joints;
  model.pose_up_axis = data.pose_up_axis;
  model.pose_forward_axis = data.pose_forward_axis;
  model.segments = synth::build_segment_table(model.gpdm.X, data.frame_labels, data.frame_sequence);
  model.frame_labels = data.frame_labels;
  model.frame_sequence = data.frame_sequence;
  model.training_poses = Y;
  say(log, "segments: " + std::to_string(model.segments.segments.size()));
}

void train_speech(const TrainingData& data, const TrainOptions& options, CoverbalModel& model, json& timings,
                  const LogFn& log, const Progress& progress) {
  if (data.crf_inputs.empty()) {
    say(log, "crf: no takes with audio; the model has no speech model (generate needs --labels-in)");
    return;
  }
  const auto t0 = Clock::now();
  crf::TrainResult r = crf::train_crf(
      data.crf_inputs, data.crf_labels, model.label_names, options.crf,
      [&](const crf::TrainingLogEntry& e) {
        std::ostringstream os;
        os << "crf: iteration " << e.iteration << " loss " << e.loss << " |g| " << e.gradient_norm << " " << e.seconds << " s";
        say(log, os.str());
      },
      progress);
  if (r.cancelled) throw Cancelled();
  model.crf = std::move(r.model);
  model.has_speech_model = true;
  timings["crf_seconds"] = seconds_since(t0);
  timings["crf_iterations"] = static_cast<int>(r.log.size());
}

CoverbalModel train_model(const std::vector<TakeSpec>& takes, const TrainOptions& options, const LogFn& log,
                          const Progress& progress) {
  const auto t_start = Clock::now();
  if (takes.empty()) throw std::invalid_argument("train: no takes given");
  if (!(options.fps > 0)) throw std::invalid_argument("train: fps must be positive");
  const bool fit_motion = options.keep_motion_from == nullptr;
  const bool fit_speech = options.keep_speech_from == nullptr;
  if (!fit_motion && !fit_speech) throw std::invalid_argument("train: nothing to train (both halves kept)");
  options.annotation.check();
  options.gpdm.check();
  options.crf.check();
  options.augment.check();

  CoverbalModel model;
  model.fps = options.fps;
  model.annotation = options.annotation;
  model.label_names = motion::label_names(options.annotation);
  model.crf_input = options.crf_input;
  if (!fit_motion) {
    const CoverbalModel& k = *options.keep_motion_from;
    model.base = k.base;
    model.pose_joints = k.pose_joints;
    model.pose_up_axis = k.pose_up_axis;
    model.pose_forward_axis = k.pose_forward_axis;
    model.fps = k.fps;
    model.annotation = k.annotation;
    model.label_names = k.label_names;
    model.gpdm = k.gpdm;
    model.forward = k.forward;
    model.backward = k.backward;
    model.segments = k.segments;
    model.frame_labels = k.frame_labels;
    model.frame_sequence = k.frame_sequence;
    model.training_poses = k.training_poses;
  }

  model.features = options.features;  // replaced by the kept speech half's below, if one is kept
  model.features.fps = model.fps;
  const TrainingData data = read_takes(takes, options, model, log, progress.sub(0.0, 0.15));
  json timings;
  if (fit_motion) train_motion(data, options, model, timings, log, progress.sub(0.15, 0.9));
  if (fit_speech) {
    train_speech(data, options, model, timings, log, progress.sub(0.9, 1.0));
  } else {
    model.crf = options.keep_speech_from->crf;
    model.has_speech_model = options.keep_speech_from->has_speech_model;
    model.crf_input = options.keep_speech_from->crf_input;
    model.features = options.keep_speech_from->features;
    if (model.has_speech_model && model.crf.label_names != model.label_names)
      throw std::invalid_argument("train: the kept speech model's labels differ from the motion model's labels");
  }
  timings["total_seconds"] = seconds_since(t_start);
  const json prov = {
      {"tool", "coverbal " COVERBAL_VERSION},
      {"date", iso_now()},
      {"files", data.files},
      {"fps", model.fps},
      {"latent_dim", options.gpdm.latent_dim},
      {"inducing_points", fit_motion ? timings.value("gpdm_inducing_points", 0) : options.gpdm.inducing_points},
      {"annotation", annotation_json(model.annotation)},
      {"augment", fit_speech ? json{{"copies", options.augment.spec()}, {"seed", options.augment.seed}} : json(nullptr)},
      {"motion_from", fit_motion ? json("trained") : json::parse(options.keep_motion_from->provenance_json)},
      {"speech_from", fit_speech ? json("trained") : json::parse(options.keep_speech_from->provenance_json)},
      {"timings", timings}};
  model.provenance_json = prov.dump();
  progress.update(1.0, "done");
  return model;
}

}  // namespace coverbal::model
