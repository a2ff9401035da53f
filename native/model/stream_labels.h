// SPDX-License-Identifier: GPL-3.0-or-later
// Speech in, labels out, as the speech is spoken: the model's speech half as a stream (LabelStream), and the same
// run over a recording (stream_speech_labels). Samples pushed at the model's analysis rate go through the causal
// features (audio/feature_stream.h), the causal CRF inputs (model/crf_input_stream.h), the observation map row by
// row (crf/observation.h expand_row, unary_window) and the fixed-lag decoder (crf/fixed_lag.h). Nothing reads
// further ahead than the latency it reports, so these are the labels a microphone would give, and their agreement
// with predict_labels() on the same file is what streaming costs (scripts/evaluate_streaming.py measures it).
//
// Latency (from a sample to the label that depends on it, algorithmic):
//   half a motion frame (the pooling window reaches 0.5 / fps past the frame's time)
//   + FeatureStream::lookahead_seconds() (pitch lag, activity lag, analysis windows)
//   + the rows of the CRF's observation window waited for: its reach ahead of a frame, max(0, context -
//     observation lag), or fewer (observation_ahead), the rest of the window then taken as the newest row, as
//     offline takes the frames past a recording's end as its last (crf/observation.h unary_at)
//   + crf_lag frames (the fixed-lag decoder).
// Each label leaves stamped with the samples that had arrived when it was decided, so its latency can be read off
// (native/tests/test_model_stream_labels.cpp holds every label to latency_seconds()). Memory is fixed at
// construction (rings sized by the lags); nothing allocates per push once they are full, but the labels appended
// to the caller's vector.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "audio/feature_stream.h"
#include "common/progress.h"
#include "crf/fixed_lag.h"
#include "model/coverbal_model.h"
#include "model/crf_input_stream.h"

namespace coverbal::model {

// The features of the "default" preset: FeatureStreamConfig's, with an activity lag of 120 ms, the largest that
// keeps the default preset's poses within 400 ms of the speech at 30 fps (stream/session.h adds the output spline's
// wait, half a model frame at 30 fps, to the labels' latency).
inline audio::FeatureStreamConfig default_stream_features() {
  audio::FeatureStreamConfig f;
  f.activity_lag = 12;
  return f;
}

// The defaults are the "default" preset below.
struct StreamLabelOptions {
  audio::FeatureStreamConfig features = default_stream_features();  // lags, hold, level and calibration windows
  double input_window_s = 60;           // the CRF inputs' running statistics (model/crf_input_stream.h)
  int crf_lag = 2;                      // motion frames the decoder waits before a label is final
  int observation_ahead = 0;            // rows of the observation window waited for; -1: all it reaches ahead
  double gesture_bias = 0;              // nats per frame on the gesture labels (crf::CrfModel::predict_fixed_lag)
  // Nats taken from every change of label in the fixed-lag decoder (the model's transition weights between two
  // different labels, less this). The causal features move more from frame to frame than the whole recording's, and
  // without the frames after a change to outweigh them the decoder follows them into label runs offline Viterbi does
  // not have (25 runs where offline has 19 on ZEGGS take 001, at 0). Chosen on the training takes' label runs
  // (docs/streaming.md, "Label runs": 19 / 15, offline's, at 1.2); 0: the model's own chain.
  double switch_penalty = 1.2;
  // Gesture Amount as a running bias (crf/model.h): the bias that moves the expected gesture share of the speech so
  // far (the last gesture_window_s of it) by the amount, solved again every second of frames and applied to the
  // frames after (the first frame's from itself). 0: none. Not with a gesture_bias.
  double gesture_amount = 0;
  double gesture_window_s = 60;
};

// Named settings, each with the latency it gives the demo model (15 fps, observation window 2 frames ahead) and
// what it was measured to cost (docs/features.md "Streaming"; scripts/evaluate_streaming.py):
//   default  pitch lag 50 ms, activity lag 120 ms, CRF lag 2 frames, no observation rows waited for, switch penalty
//            1.2: 0.358 s, and 0.391 s for poses at 30 fps (the 400 ms budget of a live character); labels agree with
//            offline on 0.974 / 0.978 of the ZEGGS takes' frames, 0.933 of jfk.flac's
//   low      pitch lag 10 ms, activity lag 70 ms, pauses held 0.325 s, CRF lag 1 frame, none waited for, switch
//            penalty 0.25 (chosen on a grid on the training takes: docs/streaming.md "Label runs"): 0.201 s, 0.234 s
//            for poses at 30 fps (250 ms budget, 0.240 s at most at any input rate); 0.9715 / 0.9764, 0.897
struct StreamPreset {
  const char* name;
  const char* description;
  StreamLabelOptions options;
};
const std::vector<StreamPreset>& stream_presets();  // "default" first
// The options of a preset; std::invalid_argument naming the presets for another name.
StreamLabelOptions stream_preset(const std::string& name);

struct StreamedLabel {
  long frame = 0;          // motion frame at the model's rate (time frame / fps)
  int label = 0;
  int64_t decided_at = 0;  // samples of the utterance that had arrived when the label was decided
};

class LabelStream {
 public:
  // Throws std::invalid_argument for a model without a speech model or bad options. The model must outlive it.
  LabelStream(const CoverbalModel& model, const StreamLabelOptions& options);
  // Mono samples at model.features.analysis_rate; appends the labels decided. InputError naming `source` for a
  // sample that is not finite or out of range.
  void push(const float* samples, std::size_t n, std::vector<StreamedLabel>& out, const char* source = "stream");
  // Ends the utterance: appends the rest of the labels; then ready for the next one (the running levels and
  // statistics carry over, frames and samples count from 0 again).
  void finish(std::vector<StreamedLabel>& out);
  // From a sample to the label that depends on it (the sum above).
  double latency_seconds() const { return latency_s_; }
  // Appends each feature row the labels come from to *rows (nullptr: none kept).
  void keep_rows(std::vector<audio::FeatureRow>* rows) { keep_ = rows; }
  // The bias on the gesture labels now (the running Gesture Amount's, or the fixed gesture_bias).
  double gesture_bias() const { return bias_now_; }

 private:
  void take_rows(bool ending, int64_t samples, std::vector<StreamedLabel>& out);
  void score(long t, long newest, int64_t samples, std::vector<StreamedLabel>& out);
  double* base_row(long frame) { return base_.data() + (frame % ring_) * B_; }

  const CoverbalModel& model_;
  StreamLabelOptions options_;
  audio::FeatureStream features_;
  CrfInputStream inputs_;
  crf::FixedLagViterbi decoder_;
  double latency_s_ = 0;
  long wait_ = 0;  // observation rows waited for
  long ring_ = 1;  // base rows held
  long B_ = 0;
  std::vector<double> base_, raw_, previous_raw_, unary_, bias_;
  // Running Gesture Amount: the unary scores of the last amount_rows_ frames (a ring) and the bias they gave.
  crf::FrameMatrix amount_ring_, amount_window_;
  long amount_rows_ = 0, amount_seen_ = 0, amount_every_ = 1;
  double bias_now_ = 0;
  crf::ChainInference amount_inference_;
  void update_amount_bias();
  std::vector<const double*> window_;
  std::vector<audio::FeatureRow> rows_;
  std::vector<audio::FeatureRow>* keep_ = nullptr;
  long arrived_ = 0, scored_ = 0, decided_ = 0;  // rows in, frames scored, labels out
  std::vector<int> tail_;
};

struct StreamLabels {
  std::vector<int> labels;                  // [T], T as for the offline features
  std::vector<audio::FeatureRow> features;  // [T] the causal feature rows the labels came from
  std::vector<int64_t> decided_at;          // [T] samples that had arrived when each label was decided
  double latency_s = 0;                     // the algorithmic latency above
};

// A LabelStream fed the file 10 ms at a time. Throws InputError naming `path` when it cannot be read or holds no
// samples, std::invalid_argument for a model without a speech model or bad options.
StreamLabels stream_speech_labels(const CoverbalModel& model, const std::string& path,
                                  const StreamLabelOptions& options = {}, const Progress& progress = {});

// The latency of those options with this model, in seconds (see above).
double stream_label_latency(const CoverbalModel& model, const StreamLabelOptions& options);

}  // namespace coverbal::model
