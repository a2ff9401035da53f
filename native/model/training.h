// SPDX-License-Identifier: GPL-3.0-or-later
// Training a CoverbalModel from takes of motion capture and speech, in four named steps:
//
//   read_takes     BVH (+ audio) per take -> poses, labels by the annotation scheme, held-out poses between
//                  frames, CRF inputs, file hashes (TrainingData)
//   train_motion   GPDM on the poses (size by gp::GpdmConfig's rule), latent predictors f and g, segments
//   train_speech   linear-chain CRF from the CRF inputs to the labels
//   provenance     files, hashes, date, tool version, settings and timings as JSON in the model
//
// Either half may be kept from an existing model instead (TrainOptions::keep_*), as the paper allows: speech
// model across speakers, motion model from one actor.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "audio/augment.h"
#include "audio/features.h"
#include "common/progress.h"
#include "crf/train.h"
#include "learn/gp/gpdm_train.h"
#include "learn/gp/latent_predictor.h"
#include "model/coverbal_model.h"
#include "motion/annotation.h"
#include "motion/pose_vector.h"

namespace coverbal::model {

// How many held-out poses Train Model's "Stop Early" (and `coverbal train --early-stopping` in the docs) uses.
inline constexpr int kDefaultEarlyStoppingPoses = 300;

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
  // Degraded copies of every take's speech the CRF also learns from, each with the take's labels (features
  // of a speed copy are computed at fps * factor, so its frames stay aligned). Default: the standard set, chosen
  // by cross-validation inside each ZEGGS training take (scripts/crf_robust_cv.py, docs/features.md "Training on
  // degraded copies"): better balanced accuracy, agreement with the clean run and share stability on both takes
  // than none, and as good as a heavier set.
  audio::AugmentConfig augment = audio::AugmentConfig::standard();
  gp::GpdmConfig gpdm;                   // inducing_points -1 (default): the size rule of gp::GpdmConfig
  // > 0: held-out early stopping of the GPDM (GpdmConfig::validation) on up to this many poses half-way
  // between consecutive training frames (each take resampled at twice the model rate; frames the model
  // rate drops, so unseen by the GPDM). 0 = off: L-BFGS runs to gpdm.lbfgs.max_iterations or its tolerances.
  int gpdm_validation_poses = 0;
  gp::PredictorConfig predictors;
  // Train only one half, taking the other from an existing model.
  const CoverbalModel* keep_motion_from = nullptr;
  const CoverbalModel* keep_speech_from = nullptr;
};

using LogFn = std::function<void(const std::string&)>;

// What read_takes gathers (sizes for N training frames over S takes at the model rate).
struct TrainingData {
  motion::Motion base;                    // skeleton + first frame of the first take
  std::vector<std::string> pose_joints;   // joints the pose vector covers
  int pose_up_axis = 1, pose_forward_axis = 2;  // and the axes of its layout (options.pose or the kept model's)
  Eigen::MatrixXd poses;                  // [N][D] (motion trained only)
  std::vector<int> frame_labels;          // [N]
  std::vector<int> frame_sequence;        // [N] take index
  std::vector<int> sequence_lengths;      // [S]
  Eigen::MatrixXd held_out_poses;         // [M][D] between training frames (early stopping), may be empty
  std::vector<Eigen::MatrixXd> crf_inputs;  // per take with audio: [T][9 or 10]
  std::vector<std::vector<int>> crf_labels; // per take with audio: [T]; each take's augmented copies follow it
  int augmented_sequences = 0;              // how many of crf_inputs are degraded copies
  nlohmann::json files = nlohmann::json::array();  // per take: paths, SHA-256, frames, audio seconds
};

// Reads every take (throws InputError naming the file on bad input, std::invalid_argument on bad options).
// `model` holds the model rate, annotation and CRF input (and, with keep_motion_from, the kept motion half
// whose skeleton and pose layout the takes must match).
TrainingData read_takes(const std::vector<TakeSpec>& takes, const TrainOptions& options, const CoverbalModel& model,
                        const LogFn& log = {}, const Progress& progress = {});
// Trains the GPDM, predictors and segment table into `model`; adds its timings to `timings`.
void train_motion(const TrainingData& data, const TrainOptions& options, CoverbalModel& model,
                  nlohmann::json& timings, const LogFn& log = {}, const Progress& progress = {});
// Trains the CRF into `model` (none when no take has audio; said in the log).
void train_speech(const TrainingData& data, const TrainOptions& options, CoverbalModel& model,
                  nlohmann::json& timings, const LogFn& log = {}, const Progress& progress = {});

// The whole training. Log lines are human-readable progress ("gpdm: iteration 12 ..."). Progress spans the
// whole training; cancelling throws Cancelled (nothing is returned half-trained).
CoverbalModel train_model(const std::vector<TakeSpec>& takes, const TrainOptions& options, const LogFn& log = {},
                          const Progress& progress = {});

}  // namespace coverbal::model
