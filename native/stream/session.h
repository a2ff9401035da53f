// SPDX-License-Identifier: GPL-3.0-or-later
// Live gestures: speech samples in as they are spoken, poses out at the output frame rate as soon as they are final.
//
//   samples at any rate --audio/resampler.h--> analysis rate --model/stream_labels.h LabelStream--> a label per
//   model frame --synth/synthesis_stream.h--> that frame's pose --synth/spline_stream.h--> output frames
//
// Every stage leaves its frames final (nothing emitted is revised), and the synthesis adds no frames of delay to the
// labels': a label change moves the pose of its own frame. An output frame between two model frames leaves with the
// later one, so a pose leaves at most latency_seconds() after its own time: the labels' latency, plus the rate
// converter's hold, plus that wait (half a model frame at 30 fps from 15; synth/spline_stream.h wait_knots()). The
// motion runs on across utterances: flush() ends one (the speech analysis restarts; the pose path goes on from where
// it was), and the next utterance's first frame follows the last one's.
//
// The session clock: model frame g (counted over the session) sits at g / model.fps seconds, output frame j at
// j / fps. An utterance lasts its samples' duration rounded up to whole model frames, so after a flush the clock may
// run up to one model frame ahead of the samples pushed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "audio/resampler.h"
#include "model/coverbal_model.h"
#include "model/stream_labels.h"
#include "synth/pose_decoding.h"
#include "synth/spline_stream.h"
#include "synth/synthesis_stream.h"
#include "synth/synthesize.h"

namespace coverbal::stream {

// What a paced sender (or a TTS player) waits beyond latency_seconds(): room for the compute of the push that makes a
// pose final. A third of a stream's poses (the output frames between two model frames, which leave with the later
// one) are decided within one push of their latency: with 10 ms pushes, on the clock `coverbal stream` keeps (started
// when the first push's samples have all arrived), that leaves them 4.3 ms at the least, and a push that plans a
// transition can take longer (up to 24-41 ms with a one-take model before the forward predictions were shared,
// 4.8-8.4 ms since; the demo model's up to 3.8 ms: scripts/bench.py, docs/streaming.md), each such push making a pose
// late by the rest. 5 ms (the compute budget a push's 99th percentile is held to) covers the demo model's slowest.
// `coverbal stream --margin-ms` overrides it.
constexpr double kSendMarginSeconds = 0.005;

struct SessionOptions {
  model::StreamLabelOptions labels = model::stream_preset("default");
  synth::SynthesisConfig synthesis;  // seed and selection/transition settings (beat timing is not streamed)
  synth::Decoding decoding = synth::kDefaultDecoding;
  double fps = 30;                   // output frame rate
  void check() const;                // std::invalid_argument
};

// Poses that became final, appended by push() and flush(); rows in order.
struct SessionPoses {
  std::vector<double> poses;          // [n][D] row-major, the model's pose vectors (model.layout())
  std::vector<long> frames;           // [n] output frame j (time j / fps on the session clock)
  std::vector<int> labels;            // [n] label of the model frame the pose leaves with
  std::vector<double> decided_s;      // [n] seconds of audio pushed over the session when the pose became final
  std::size_t size() const { return frames.size(); }
  void clear();
};

class Session {
 public:
  // std::invalid_argument for a model without a speech model or bad options. The model must outlive the session.
  Session(const model::CoverbalModel& model, const SessionOptions& options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // Samples at `rate` Hz, interleaved [frames][channels] (mixed down by averaging the channels). The first push fixes
  // the rate until flush(); another rate then is std::invalid_argument. InputError naming `source` for a sample that
  // is not finite or out of range (the session goes on without it).
  void push(const float* samples, std::size_t frames, int channels, double rate, SessionPoses& out,
            const char* source = "stream");
  void push(const float* samples, std::size_t n, double rate, SessionPoses& out, const char* source = "stream") {
    push(samples, n, 1, rate, out, source);
  }
  // Ends the utterance: the rest of its poses.
  void flush(SessionPoses& out);
  // How far the output lags the input, seconds: the most by which a pose leaves after its own time on the session
  // clock (the labels' latency, the rate converter's hold once a rate other than the analysis rate was pushed, and
  // the output spline's wait), at sample granularity: a push of n samples may decide a pose up to n samples later.
  double latency_seconds() const;
  // When a paced sender sends a pose, seconds after its own time, and what a TTS player delays the sound by: the
  // latency and a margin for compute (>= 0).
  double send_delay_seconds(double margin_s = kSendMarginSeconds) const;
  double label_latency_seconds() const { return labels_.latency_seconds(); }
  int dimension() const { return synthesis_.dimension(); }
  double fps() const { return options_.fps; }
  synth::Decoding decoding() const { return decoding_; }
  long model_frames() const { return synthesis_.frames(); }
  const synth::SynthesisStreamCounts& counts() const { return synthesis_.counts(); }
  std::vector<std::string> warnings() const { return warnings_; }

 private:
  void take(SessionPoses& out);

  const model::CoverbalModel& model_;
  SessionOptions options_;
  std::vector<std::string> warnings_;  // before decoding_: its initialiser appends to it
  synth::Decoding decoding_;
  std::unique_ptr<synth::LatentPredictor> forward_, backward_;
  std::unique_ptr<synth::PoseDecoder> decoder_;
  synth::CaptureData capture_;
  model::LabelStream labels_;
  synth::SynthesisStream synthesis_;
  synth::SplineStream spline_;
  std::unique_ptr<audio::StreamResampler> resampler_;
  double rate_ = 0;          // of this utterance's pushes (0: none yet)
  double held_s_ = 0;        // the converter's hold at that rate
  double pushed_s_ = 0;      // audio pushed over the session, seconds
  long utterance_start_ = 0; // session model frame of this utterance's frame 0
  int64_t utterance_samples_ = 0;  // samples pushed in this utterance (at its rate)
  std::vector<float> converted_, mixed_;
  std::vector<model::StreamedLabel> decided_;
};

}  // namespace coverbal::stream
