// SPDX-License-Identifier: GPL-3.0-or-later
#include "stream/session.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "audio/decode.h"
#include "model/generation.h"
#include "model/gpdm_adapters.h"

namespace coverbal::stream {
namespace {

const model::CoverbalModel& checked(const model::CoverbalModel& model, const SessionOptions& options) {
  options.check();
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): nothing to stream");
  // Every label the speech model can give must have motion to play, or the stream would stop at its first frame.
  for (int k = 0; k < model.crf.num_labels(); ++k) {
    bool found = false;
    for (const synth::MotionSegment& seg : model.segments.segments) found = found || seg.label == k;
    if (!found)
      throw std::invalid_argument("this model's speech model gives label " + std::to_string(k) +
                                  ", which no training segment has: nothing to stream for it");
  }
  return model;
}

}  // namespace

void SessionOptions::check() const {
  if (!(fps > 0) || !std::isfinite(fps) || fps > 1000) throw std::invalid_argument("stream: fps must be in (0, 1000]");
  synthesis.check();
  if (synthesis.beat_timing) throw std::invalid_argument("stream: beat timing is not streamed");
}

void SessionPoses::clear() {
  poses.clear();
  frames.clear();
  labels.clear();
  decided_s.clear();
}

Session::Session(const model::CoverbalModel& model, const SessionOptions& options)
    : model_(checked(model, options)),
      options_(options),
      warnings_(),
      decoding_(model::usable_decoding(model, options.decoding, &warnings_)),
      forward_(std::make_unique<model::GpdmPredictor>(model.forward)),
      backward_(std::make_unique<model::GpdmPredictor>(model.backward)),
      decoder_(std::make_unique<model::GpdmDecoder>(model.gpdm)),
      capture_(model::capture_data(model)),
      labels_(model, options.labels),
      synthesis_(model.segments, *forward_, *backward_, *decoder_,
                 decoding_ == synth::Decoding::kCapture ? &capture_ : nullptr, options.synthesis),
      spline_(synthesis_.dimension(), model.fps, options.fps) {
  decided_.reserve(64);
}

Session::~Session() = default;

double Session::latency_seconds() const {
  return labels_.latency_seconds() + held_s_ + spline_.wait_knots() / model_.fps;
}

double Session::send_delay_seconds(double margin_s) const {
  if (!(margin_s >= 0 && std::isfinite(margin_s)))
    throw std::invalid_argument("stream session: the send margin must be >= 0 seconds");
  return latency_seconds() + margin_s;
}

void Session::take(SessionPoses& out) {
  // The labels are taken whatever happens: one the synthesis refuses must not stay queued for every later push.
  struct Clear {
    std::vector<model::StreamedLabel>& v;
    ~Clear() { v.clear(); }
  } clear{decided_};
  for (const model::StreamedLabel& l : decided_) {
    if (utterance_start_ + l.frame != synthesis_.frames())
      throw std::logic_error("stream: label of frame " + std::to_string(l.frame) + " out of order");
    const Eigen::VectorXd& pose = synthesis_.push(l.label);
    const long first = spline_.frames_out();
    const long n = spline_.push(pose, synthesis_.planned_pose(), out.poses);
    for (long i = 0; i < n; ++i) {
      out.frames.push_back(first + i);
      out.labels.push_back(l.label);
      out.decided_s.push_back(pushed_s_);
    }
  }
}

void Session::push(const float* samples, std::size_t frames, int channels, double rate, SessionPoses& out,
                   const char* source) {
  if (channels < 1) throw std::invalid_argument("stream: channels must be >= 1");
  if (frames == 0) return;
  const double analysis = model_.features.analysis_rate;
  if (rate_ == 0) {
    audio::check_resample_rates(rate, analysis);
  } else if (rate != rate_) {
    throw std::invalid_argument("stream: samples at " + std::to_string(rate) + " Hz in an utterance pushed at " +
                                std::to_string(rate_) + " Hz (flush() first)");
  }
  // Checked before the converter, which would smear a bad sample over its neighbours and keep it in its state.
  audio::check_samples(samples, frames, channels, source, utterance_samples_);
  if (rate_ == 0) {
    rate_ = rate;
    if (rate != analysis) resampler_ = std::make_unique<audio::StreamResampler>(rate, analysis);
  }
  const float* mono = samples;
  if (channels > 1) {
    mixed_.resize(frames);
    audio::mix_down(samples, frames, channels, mixed_.data());
    mono = mixed_.data();
  }
  utterance_samples_ += static_cast<int64_t>(frames);
  pushed_s_ += static_cast<double>(frames) / rate;
  if (resampler_) {
    converted_.clear();
    resampler_->push(mono, frames, converted_);
    held_s_ = std::max(held_s_, resampler_->held_samples() / analysis);
    labels_.push(converted_.data(), converted_.size(), decided_, source);
  } else {
    labels_.push(mono, frames, decided_, source);
  }
  take(out);
}

void Session::flush(SessionPoses& out) {
  if (resampler_) {
    converted_.clear();
    resampler_->finish(converted_);
    labels_.push(converted_.data(), converted_.size(), decided_);
  }
  labels_.finish(decided_);
  take(out);
  utterance_start_ = synthesis_.frames();
  resampler_.reset();
  rate_ = 0;
  utterance_samples_ = 0;
}

}  // namespace coverbal::stream
