// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/generation.h"

#include <algorithm>
#include <cmath>

#include "audio/decode.h"
#include "model/gpdm_adapters.h"
#include "common/error.h"
#include "motion/kinematics.h"
#include "motion/pose_vector.h"
#include "synth/resample.h"

namespace coverbal::model {

void GenerateOptions::check() const {
  if (!(fps > 0) || !std::isfinite(fps) || fps > 1000) throw std::invalid_argument("generate: fps must be in (0, 1000]");
  crf::check_gesture_amount(gesture_amount);
  synthesis.check();
}

audio::FeatureTrack speech_features(const CoverbalModel& model, const std::string& path, const Progress& progress) {
  audio::FeatureConfig fc = model.features;
  fc.fps = model.fps;
  return audio::compute_features_file(path, fc, progress);
}

audio::FeatureTrack speech_features(const CoverbalModel& model, const float* samples, std::size_t n, int channels,
                                    double rate, const Progress& progress, const std::string& source) {
  audio::FeatureConfig fc = model.features;
  fc.fps = model.fps;
  return audio::compute_features_samples(samples, n, channels, rate, fc, progress, source);
}

Generated generate_from_file(const CoverbalModel& model, const std::string& path, const GenerateOptions& options,
                             const Progress& progress) {
  options.check();
  if (!model.has_speech_model)
    throw InputError(path, "the model has no speech model (trained from motion only): give a label track instead");
  return generate_from_features(model, speech_features(model, path, progress.sub(0.0, 0.4)), options,
                                progress.sub(0.4, 1.0));
}

Generated generate_from_samples(const CoverbalModel& model, const float* samples, std::size_t n, int channels,
                                double rate, const GenerateOptions& options, const Progress& progress) {
  options.check();
  if (!model.has_speech_model)
    throw std::invalid_argument("the model has no speech model (trained from motion only): give a label track instead");
  return generate_from_features(model, speech_features(model, samples, n, channels, rate, progress.sub(0.0, 0.4)),
                                options, progress.sub(0.4, 1.0));
}

crf::Prediction predict_labels(const CoverbalModel& model, const audio::FeatureTrack& features,
                               double gesture_amount) {
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): pass a label track instead");
  if (features.values.rows() == 0) throw std::invalid_argument("no audio frames to label");
  return model.crf.predict(crf_input_matrix(features, model.crf_input), gesture_amount);
}

std::vector<int> predict_labels_fixed_lag(const CoverbalModel& model, const audio::FeatureTrack& features, int lag,
                                          double gesture_bias) {
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): pass a label track instead");
  if (features.values.rows() == 0) throw std::invalid_argument("no audio frames to label");
  return model.crf.predict_fixed_lag(crf_input_matrix(features, model.crf_input), lag, gesture_bias);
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

synth::Decoding usable_decoding(const CoverbalModel& model, synth::Decoding requested,
                                std::vector<std::string>* warnings) {
  if (requested != synth::Decoding::kCapture || model.training_poses.size() > 0) return requested;
  if (warnings)
    warnings->push_back("the model was written before Coverbal stored its training poses: decoded by the GP mean "
                        "(retrain it for motion played from the capture)");
  return synth::Decoding::kGpMean;
}

synth::CaptureData capture_data(const CoverbalModel& model) {
  return synth::CaptureData{&model.training_poses, &model.gpdm.sequence_lengths, model.fps};
}

Eigen::VectorXd training_wrist_speed(const CoverbalModel& model, synth::Decoding decoding) {
  const bool captured = decoding == synth::Decoding::kCapture && model.training_poses.size() > 0;
  const Eigen::MatrixXd& fitted = captured ? model.training_poses : model.gpdm.fitted;
  Eigen::VectorXd speed(fitted.rows());
  motion::AnnotationConfig annotation = model.annotation;
  annotation.scheme = motion::AnnotationScheme::kWristHeight;  // only the speed track is wanted
  Eigen::Index row = 0;
  for (int length : model.gpdm.sequence_lengths) {
    const motion::Motion m = motion_from_poses(model, fitted.middleRows(row, length), model.fps);
    speed.segment(row, length) = motion::annotate(m, annotation, "the model's training motion").wrist_speed;
    row += length;
  }
  if (row != fitted.rows()) throw std::invalid_argument("training_wrist_speed: sequence lengths do not cover the model's frames");
  return speed;
}

motion::Motion motion_from_poses(const CoverbalModel& model, const Eigen::MatrixXd& poses, double fps) {
  const motion::Motion::RowMatrix Y = poses;
  motion::Motion m;
  m.skeleton = model.base.skeleton;
  m.frame_time = 1.0 / fps;
  m.channels = motion::encode(m.skeleton, motion::from_pose_vectors(m.skeleton, Y, model.layout(), motion::decode(model.base)));
  return m;
}

Generated generate_from_labels(const CoverbalModel& model, const std::vector<int>& labels, double duration_s,
                               const GenerateOptions& options, const Progress& progress,
                               const audio::FeatureTrack* features) {
  options.check();
  if (labels.empty()) throw std::invalid_argument("generate: the label track is empty");
  const int K = static_cast<int>(model.label_names.size());
  for (size_t t = 0; t < labels.size(); ++t)
    if (labels[t] < 0 || labels[t] >= K)
      throw std::invalid_argument("generate: label " + std::to_string(labels[t]) + " at frame " + std::to_string(t) +
                                  " is not one of the model's " + std::to_string(K) + " labels");
  Generated g;
  g.labels = labels;
  g.duration_s = duration_s > 0 ? duration_s : labels.size() / model.fps;
  const GpdmPredictor f(model.forward), b(model.backward);
  synth::BeatTarget beat;
  if (options.synthesis.beat_timing) {
    if (!features) throw std::invalid_argument("generate: beat timing needs the speech (audio) the labels belong to");
    if (std::abs(features->fps - model.fps) > 1e-9)
      throw std::invalid_argument("generate: speech features are at " + std::to_string(features->fps) +
                                  " fps, the model runs at " + std::to_string(model.fps));
    beat.drive = speech_drive(*features, static_cast<long>(labels.size()));
    beat.training_speed = training_wrist_speed(model, options.decoding);
  }
  g.synthesis = synth::synthesize(labels, model.segments, f, b, options.synthesis, progress.sub(0.0, 0.8),
                                  options.synthesis.beat_timing ? &beat : nullptr);
  g.latent = g.synthesis.latent;
  const long frames_out = std::max(1L, std::lround(g.duration_s * options.fps));
  progress.update(0.85, "decoding poses");
  const GpdmDecoder decoder(model.gpdm);
  g.decoding = usable_decoding(model, options.decoding, &g.warnings);
  const synth::CaptureData capture = capture_data(model);
  g.motion = motion_from_poses(
      model, synth::decode_synthesis(decoder, g.synthesis, g.decoding, capture, model.fps, options.fps, frames_out),
      options.fps);
  progress.update(1.0, "done");
  return g;
}

Generated generate_for_speech_labels(const CoverbalModel& model, const std::vector<int>& labels, const Speech* speech,
                                     double duration_s, const GenerateOptions& options, const Progress& progress) {
  options.check();
  const bool beat = options.synthesis.beat_timing;
  if (!speech) {
    if (beat) throw std::invalid_argument("generate: beat timing needs the speech the labels belong to");
    return generate_from_labels(model, labels, duration_s, options, progress);
  }
  audio::FeatureTrack features;
  double duration = duration_s;
  if (beat) {
    features = speech->path.empty()
                   ? speech_features(model, speech->samples, speech->frames, speech->channels, speech->rate,
                                     progress.sub(0.0, 0.4), speech->name)
                   : speech_features(model, speech->path, progress.sub(0.0, 0.4));
    if (duration <= 0) duration = features.duration_s;
  } else if (duration <= 0) {
    if (!speech->path.empty())  // only the duration is needed: the header, not the features
      duration = audio::open_file_source(speech->path, model.features.analysis_rate)->info().duration_s();
    else if (speech->rate > 0)
      duration = static_cast<double>(speech->frames) / speech->rate;
    else
      throw InputError(speech->source(), "sample rate must be > 0");
  }
  const long expected = static_cast<long>(std::ceil(duration * model.fps - 1e-9));
  if (std::abs(expected - static_cast<long>(labels.size())) > 1)
    throw InputError(speech->source(), std::to_string(labels.size()) + " labels, but the speech needs " +
                                           std::to_string(expected) + " at " + std::to_string(model.fps) + " fps");
  return generate_from_labels(model, labels, duration, options, beat ? progress.sub(0.4, 1.0) : progress,
                              beat ? &features : nullptr);
}

Generated generate_from_features(const CoverbalModel& model, const audio::FeatureTrack& features,
                                 const GenerateOptions& options, const Progress& progress) {
  progress.update(0.0, "labelling speech");
  crf::Prediction p = predict_labels(model, features, options.gesture_amount);
  Generated g = generate_from_labels(model, p.labels, features.duration_s, options, progress.sub(0.1, 1.0), &features);
  g.marginals = p.marginals;
  g.speaking = features.speaking;
  g.warnings.insert(g.warnings.begin(), features.source.warnings.begin(), features.source.warnings.end());
  return g;
}

}  // namespace coverbal::model
