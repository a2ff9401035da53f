// SPDX-License-Identifier: GPL-3.0-or-later
// A trained Coverbal model: both learned mappings of Chiu & Marsella (2014) plus what is needed to turn
// their output back into motion on the training skeleton.
//
//   speech -> annotation:  audio features (audio/features.h) -> linear-chain CRF (crf/) -> labels [T]
//   annotation -> motion:  labels -> segment selection + GP interpolation in the GPDM latent space (synth/)
//                          -> latent path [T][Q] -> (cubic resampling to the output rate) -> GP mean poses
//                          -> joint rotations on the training skeleton (motion/pose_vector.h)
//
// The two halves may come from different data (model/training.h). The file is a Container (container.h,
// safetensors layout); docs/model-format.md lists every key. Generation: model/generation.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "audio/features.h"
#include "crf/model.h"
#include "learn/gp/gpdm.h"
#include "learn/gp/latent_predictor.h"
#include "model/container.h"
#include "motion/annotation.h"
#include "motion/pose_vector.h"
#include "synth/segments.h"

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
std::string crf_input_names(const char* separator = ", ");  // every kind, the default first
// The CRF's input matrix [T][9 or 10] for a feature track.
Eigen::MatrixXd crf_input_matrix(const audio::FeatureTrack& features, CrfInput input);

// The feature settings of models written before they were stored in the file (the defaults of those versions).
audio::FeatureConfig legacy_features();

class CoverbalModel {
 public:
  // ---- motion side ----
  motion::Motion base;                   // training skeleton + one frame: the pose uncovered joints and the
                                         // root translation keep (first training frame)
  std::vector<std::string> pose_joints;  // joints the pose vector covers, in layout order
  int pose_up_axis = 1;                  // the PoseVectorConfig axes the poses were measured with (the root's
  int pose_forward_axis = 2;             // heading is taken off about up_axis, facing forward_axis)
  double fps = 15;                       // model frame rate (features, labels, latent path)
  motion::AnnotationConfig annotation;   // how training frames were labelled
  std::vector<std::string> label_names;  // [K]
  gp::GpdmModel gpdm;
  gp::SecondOrderPredictor forward, backward;
  synth::SegmentTable segments;          // latent = gpdm.X
  std::vector<int> frame_labels;         // [N] training labels (for the manifold plot)
  std::vector<int> frame_sequence;       // [N] training take of every frame
  // [N][D] the training frames' pose vectors (the rows of gpdm.X): what `capture` decoding plays
  // (synth/pose_decoding.h). Empty in models written before they were stored (those decode by the GP mean).
  Eigen::MatrixXd training_poses;
  // ---- speech side ----
  bool has_speech_model = false;
  CrfInput crf_input = CrfInput::kRelativeAndSpeaking;
  // How the CRF's speech features were measured (fps aside: the model's own); generation measures new speech the
  // same way. Stored as metadata "speech.features"; models written before it was stored read legacy_features().
  audio::FeatureConfig features;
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

}  // namespace coverbal::model
