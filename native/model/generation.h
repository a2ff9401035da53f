// SPDX-License-Identifier: GPL-3.0-or-later
// Speech in, gestures out, with a trained CoverbalModel:
//
//   speech_features        audio (a file, or samples in memory) -> features at the model rate
//   predict_labels         features -> CRF labels [T] and marginals [T][K]
//   generate_from_labels   labels (the CRF's or an artist's) -> segments joined in latent space (synth/) ->
//                          poses (synth/pose_decoding.h: the captured frames the pieces copy, transitions from
//                          the GP mean joined to them; or the paper's GP mean throughout) -> Motion
//   generate_*             the chain from features, a file or samples
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "audio/features.h"
#include "common/progress.h"
#include "crf/model.h"
#include "model/coverbal_model.h"
#include "motion/skeleton.h"
#include "synth/pose_decoding.h"
#include "synth/synthesize.h"

namespace coverbal::model {

struct GenerateOptions {
  double fps = 30;                      // output BVH frame rate (any, e.g. 29.97)
  double gesture_amount = 0;            // shift of the speech model's decision, [-1, 1] (crf/model.h); 0: its own
  synth::SynthesisConfig synthesis;     // seed, selection, transition and beat-timing parameters
  // How poses come from the synthesized path. `capture` needs the model's training poses; a model written before
  // they were stored decodes by the GP mean and says so in Generated::warnings.
  synth::Decoding decoding = synth::kDefaultDecoding;
  void check() const;                   // throws std::invalid_argument
};

struct Generated {
  motion::Motion motion;                // on the training skeleton at options.fps
  std::vector<int> labels;              // [T] at the model rate
  Eigen::MatrixXd marginals;            // [T][K] CRF confidence (empty when labels were given)
  Eigen::MatrixXd latent;               // [T][Q] at the model rate
  std::vector<uint8_t> speaking;        // [T] speech activity (empty when labels were given)
  double duration_s = 0;                // audio duration the output covers
  std::vector<std::string> warnings;    // what reading the speech or decoding worked around (e.g. a truncated file)
  synth::Decoding decoding = synth::kDefaultDecoding;  // the decoding used
  synth::SynthesisResult synthesis;
};

// Speech features at the model's rate (what its CRF was trained on). A file: any format libsndfile reads
// (InputError naming it when it cannot be read or holds no samples). Samples: interleaved [n][channels] at
// `rate` Hz, named `source` in errors.
audio::FeatureTrack speech_features(const CoverbalModel& model, const std::string& path, const Progress& progress = {});
audio::FeatureTrack speech_features(const CoverbalModel& model, const float* samples, std::size_t n, int channels,
                                    double rate, const Progress& progress = {}, const std::string& source = "samples");

// Labels of a feature track by the model's CRF: (labels, marginals).
crf::Prediction predict_labels(const CoverbalModel& model, const audio::FeatureTrack& features,
                               double gesture_amount = 0);
// The labels the model's CRF gives the same features when it decodes them as a stream, each frame final `lag`
// frames after it (crf::CrfModel::predict_fixed_lag; gesture_bias in nats per frame, 0 = the model's own).
std::vector<int> predict_labels_fixed_lag(const CoverbalModel& model, const audio::FeatureTrack& features, int lag,
                                          double gesture_bias = 0);

// From audio features (the whole speech->motion pipeline). The output has round(duration * fps) frames.
Generated generate_from_features(const CoverbalModel& model, const audio::FeatureTrack& features,
                                 const GenerateOptions& options, const Progress& progress = {});
// speech_features then generate_from_features (progress: 40 % features, 60 % the rest).
Generated generate_from_file(const CoverbalModel& model, const std::string& path, const GenerateOptions& options,
                             const Progress& progress = {});
Generated generate_from_samples(const CoverbalModel& model, const float* samples, std::size_t n, int channels,
                                double rate, const GenerateOptions& options, const Progress& progress = {});
// From a label track at the model rate (skips the CRF: edited annotations). duration_s <= 0 means
// labels.size() / model.fps. features: the speech the labels belong to (at the model rate), needed only for
// beat timing (options.synthesis.beat_timing; std::invalid_argument without it).
Generated generate_from_labels(const CoverbalModel& model, const std::vector<int>& labels, double duration_s,
                               const GenerateOptions& options, const Progress& progress = {},
                               const audio::FeatureTrack* features = nullptr);

// The speech a label track belongs to: a file (any format libsndfile reads), or samples in memory, interleaved
// [frames][channels] at `rate` Hz, named `name` in errors.
struct Speech {
  std::string path;
  const float* samples = nullptr;
  std::size_t frames = 0;
  int channels = 1;
  double rate = 0;
  std::string name = "samples";
  const std::string& source() const { return path.empty() ? name : path; }
};

// "Labels + speech -> motion" (an artist's edited track, `generate --labels-in`, Resynthesize): labels at the model
// rate, with the speech they belong to or none. duration_s <= 0: the speech's duration (read from the file's header
// unless beat timing needs its features), or labels.size() / model.fps without speech. With speech, the track must
// have ceil(duration * model.fps) labels, give or take one (InputError naming the speech otherwise). Beat timing
// (options.synthesis.beat_timing) needs the speech (std::invalid_argument without it). Progress: 40 % features
// when beat timing computes them, the rest synthesis.
Generated generate_for_speech_labels(const CoverbalModel& model, const std::vector<int>& labels, const Speech* speech,
                                     double duration_s, const GenerateOptions& options, const Progress& progress = {});

// Poses [M][D] in the model's pose layout -> Motion on the training skeleton at fps (uncovered joints and the
// root translation from the model's base frame).
motion::Motion motion_from_poses(const CoverbalModel& model, const Eigen::MatrixXd& poses, double fps);

// The decoding a model can give: `capture` needs its training poses; a model written before they were stored decodes
// by the GP mean, and a warning saying so is appended to *warnings (when given).
synth::Decoding usable_decoding(const CoverbalModel& model, synth::Decoding requested,
                                std::vector<std::string>* warnings = nullptr);
// The training capture `capture` decoding plays (the model must outlive it).
synth::CaptureData capture_data(const CoverbalModel& model);

// ---- beat timing (synth/beat_warp.h) ----

// The speech drive [frames]: loudness in dB (FeatureTrack::loudness_db), floored 40 dB below its 95th percentile
// (silence and breath noise carry no timing), then a centred 0.2 s moving average. Padded with its last value
// (or truncated) to `frames`.
Eigen::VectorXd speech_drive(const audio::FeatureTrack& features, long frames);
// Wrist speed [N] of every training frame as the decoding plays it back (the annotation's definition,
// motion/annotation.h): the captured poses for `capture` (when the model has them), else the GP mean of gpdm.X.
Eigen::VectorXd training_wrist_speed(const CoverbalModel& model, synth::Decoding decoding = synth::kDefaultDecoding);

}  // namespace coverbal::model
