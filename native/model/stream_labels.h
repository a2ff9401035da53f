// SPDX-License-Identifier: GPL-3.0-or-later
// Speech -> labels as a live stream gives them, run on a recording: the audio pushed 10 ms at a time through the
// causal features (audio/feature_stream.h), the causal CRF inputs (model/crf_input_stream.h) and the model's CRF
// decoded with a fixed lag (crf/fixed_lag.h). Nothing in it reads ahead further than the latency it reports, so
// these are the labels a microphone would give, and their agreement with predict_labels() on the same file is
// what streaming costs (scripts/evaluate_streaming.py measures it).
//
// Latency (from a sample to the label that depends on it, algorithmic):
//   half a motion frame (the pooling window reaches 0.5 / fps past the frame's time)
//   + FeatureStream::lookahead_seconds() (pitch lag, activity lag, analysis windows)
//   + the frames of the CRF's observation window waited for: its reach ahead of a frame, max(0, context -
//     observation lag), or fewer (observation_ahead), the rest of the window then taken as the newest row, as
//     offline takes the frames past a recording's end as its last (crf/observation.h unary_at)
//   + crf_lag frames (the fixed-lag decoder).
#pragma once

#include <string>
#include <vector>

#include "audio/feature_stream.h"
#include "common/progress.h"
#include "model/coverbal_model.h"

namespace coverbal::model {

struct StreamLabelOptions {
  audio::FeatureStreamConfig features;  // lags, hold, level and calibration windows
  double input_window_s = 60;           // the CRF inputs' running statistics (model/crf_input_stream.h)
  int crf_lag = 2;                      // motion frames the decoder waits before a label is final
  int observation_ahead = -1;           // rows of the observation window waited for; -1: all it reaches ahead
  double gesture_bias = 0;              // nats per frame on the gesture labels (crf::CrfModel::predict_fixed_lag)
};

struct StreamLabels {
  std::vector<int> labels;                    // [T], T as for the offline features
  std::vector<audio::FeatureRow> features;    // [T] the causal feature rows the labels came from
  double latency_s = 0;                       // the algorithmic latency above
};

// Throws InputError naming `path` when it cannot be read or holds no samples, std::invalid_argument for a model
// without a speech model or bad options.
StreamLabels stream_speech_labels(const CoverbalModel& model, const std::string& path,
                                  const StreamLabelOptions& options = {}, const Progress& progress = {});

// The latency of those options with this model, in seconds (see above).
double stream_label_latency(const CoverbalModel& model, const StreamLabelOptions& options);

}  // namespace coverbal::model
