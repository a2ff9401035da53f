// SPDX-License-Identifier: GPL-3.0-or-later
// A trained Coverbal model: both learned mappings of Chiu & Marsella (2014) plus what is needed to turn
// their output back into motion on the training skeleton.
//
//   speech -> annotation:  audio features (audio/features.h) -> linear-chain CRF (crf/) -> labels [T]
//   annotation -> motion:  labels -> segment selection + GP interpolation in the GPDM latent space (synth/)
//                          -> latent path [T][Q] -> (cubic resampling to the output rate) -> GP mean poses
//                          -> joint rotations on the training skeleton (motion/pose_vector.h)
//
// The two halves may come from different data (CoverbalModel::has_speech_model / replace_*). The file is a
// Container (container.h, safetensors layout); docs/model-format.md lists every key.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "audio/features.h"
#include "common/progress.h"
#include "crf/model.h"
#include "crf/train.h"
#include "learn/gp/gpdm.h"
#include "learn/gp/latent_predictor.h"
#include "model/container.h"
#include "motion/annotation.h"
#include "motion/pose_vector.h"
#include "synth/segments.h"
#include "synth/synthesize.h"

namespace coverbal::model {

inline constexpr int kModelFormatVersion = 1;

// What the CRF reads per frame. The speech-activity flag is a strong cue for the wrist-height labels
// (docs/crf.md), so the default appends it to the paper's 9 features.
enum class CrfInput {
  kNormalized,         // the 9 features, z-scored per utterance (FeatureTrack::normalized)
  kValues,             // the 9 features in physical units (FeatureTrack::values)
  kValuesAndSpeaking,  // the 9 values plus the speech-activity flag (10 columns)
  kNormalizedAndSpeaking,  // the 9 z-scored features plus the speech-activity flag (10 columns)
  // The 9 values with the two recording- and speaker-dependent ones made relative to the utterance: f0 in
  // semitones re the median voiced f0, energy in dB re the median speaking energy; plus the flag. Other
  // columns are already gain-free (slopes, NAQ, peak slope, stationarity, tenseness).
  kRelativeAndSpeaking,
};
// "normalized", "values", "values+speaking", "normalized+speaking", "relative+speaking"
const char* crf_input_name(CrfInput input);
CrfInput parse_crf_input(const std::string& name);  // throws std::invalid_argument
// The CRF's input matrix [T][9 or 10] for a feature track.
Eigen::MatrixXd crf_input_matrix(const audio::FeatureTrack& features, CrfInput input);

class CoverbalModel {
 public:
  // ---- motion side ----
  motion::Motion base;                   // training skeleton + one frame: the pose uncovered joints and the
                                         // root translation keep (first training frame)
  std::vector<std::string> pose_joints;  // joints the pose vector covers, in layout order
  double fps = 15;                       // model frame rate (features, labels, latent path)
  motion::AnnotationConfig annotation;   // how training frames were labelled
  std::vector<std::string> label_names;  // [K]
  gp::GpdmModel gpdm;
  gp::SecondOrderPredictor forward, backward;
  synth::SegmentTable segments;          // latent = gpdm.X
  std::vector<int> frame_labels;         // [N] training labels (for the manifold plot)
  std::vector<int> frame_sequence;       // [N] training take of every frame
  // ---- speech side ----
  bool has_speech_model = false;
  CrfInput crf_input = CrfInput::kRelativeAndSpeaking;
  crf::CrfModel crf;
  // ---- provenance (JSON text: training files and hashes, date, tool version, settings, timings) ----
  std::string provenance_json = "{}";

  motion::PoseLayout layout() const;

  Container to_container() const;
  // Throws InputError naming the container's source on a missing key, wrong version or inconsistent content.
  static CoverbalModel from_container(const Container& c);
  void save(const std::string& path) const;       // atomic
  static CoverbalModel load(const std::string& path);
};

// ---- training ----

struct TakeSpec {
  std::string bvh;
  std::string audio;  // empty: motion only (trains the motion model, not the CRF)
};

struct TrainOptions {
  double fps = 15;                       // the paper's rate
  motion::AnnotationConfig annotation;
  motion::PoseVectorConfig pose;
  audio::FeatureConfig features;         // its fps is overridden by `fps`
  CrfInput crf_input = CrfInput::kRelativeAndSpeaking;
  crf::TrainConfig crf;
  gp::GpdmConfig gpdm;
  // > 0: held-out early stopping of the GPDM (GpdmConfig::validation_*) on up to this many poses half-way
  // between consecutive training frames (each take resampled at twice the model rate; frames the model
  // rate drops, so unseen by the GPDM). 0 = off: L-BFGS runs to gpdm.max_iterations or its tolerances.
  int gpdm_validation_poses = 0;
  gp::PredictorConfig predictors;
  // Train only one half, taking the other from an existing model (the paper's point: speech model across
  // speakers, motion model from one actor).
  const CoverbalModel* keep_motion_from = nullptr;
  const CoverbalModel* keep_speech_from = nullptr;
};

// Log lines are human-readable progress ("gpdm: iteration 12 ..."). Progress spans the whole training;
// cancelling throws Cancelled (nothing is returned half-trained).
CoverbalModel train_model(const std::vector<TakeSpec>& takes, const TrainOptions& options,
                          const std::function<void(const std::string&)>& log = {}, const Progress& progress = {});

// ---- generation ----

struct GenerateOptions {
  double fps = 30;                      // output BVH frame rate (any, e.g. 29.97)
  synth::SynthesisConfig synthesis;     // seed, selection, transition and beat-timing parameters
};

struct Generated {
  motion::Motion motion;                // on the training skeleton at options.fps
  std::vector<int> labels;              // [T] at the model rate
  Eigen::MatrixXd marginals;            // [T][K] CRF confidence (empty when labels were given)
  Eigen::MatrixXd latent;               // [T][Q] at the model rate
  std::vector<uint8_t> speaking;        // [T] speech activity (empty when labels were given)
  double duration_s = 0;                // audio duration the output covers
  synth::SynthesisResult synthesis;
};

// From audio features (the whole speech->motion pipeline). The output has round(duration * fps) frames.
Generated generate_from_features(const CoverbalModel& model, const audio::FeatureTrack& features,
                                 const GenerateOptions& options, const Progress& progress = {});
// From a label track at the model rate (skips the CRF: edited annotations). duration_s <= 0 means
// labels.size() / model.fps. features: the speech the labels belong to (at the model rate), needed only for
// beat timing (options.synthesis.beat_timing; std::invalid_argument without it).
Generated generate_from_labels(const CoverbalModel& model, const std::vector<int>& labels, double duration_s,
                               const GenerateOptions& options, const Progress& progress = {},
                               const audio::FeatureTrack* features = nullptr);

// ---- beat timing (synth/beat_warp.h) ----

// The speech drive [frames]: loudness in dB (FeatureTrack::loudness_db), floored 40 dB below its 95th percentile
// (silence and breath noise carry no timing), then a centred 0.2 s moving average. Padded with its last value
// (or truncated) to `frames`.
Eigen::VectorXd speech_drive(const audio::FeatureTrack& features, long frames);
// Wrist speed [N] of the model's own reconstruction of every training frame (GP mean of gpdm.X, per take; the
// annotation's definition, motion/annotation.h): what the synthesis actually plays back.
Eigen::VectorXd training_wrist_speed(const CoverbalModel& model);
// Labels of a feature track by the model's CRF: (labels, marginals).
crf::Prediction predict_labels(const CoverbalModel& model, const audio::FeatureTrack& features);

}  // namespace coverbal::model
