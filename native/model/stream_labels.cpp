// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/stream_labels.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "audio/decode.h"
#include "common/error.h"

namespace coverbal::model {

namespace {

audio::FeatureConfig stream_feature_config(const CoverbalModel& model) {
  audio::FeatureConfig fc = model.features;
  fc.fps = model.fps;
  return fc;
}

const CoverbalModel& checked(const CoverbalModel& model, const StreamLabelOptions& options) {
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): nothing to stream");
  if (options.crf_lag < 0) throw std::invalid_argument("stream labels: the CRF lag must be >= 0 frames");
  if (options.observation_ahead < -1)
    throw std::invalid_argument("stream labels: observation_ahead must be >= 0 frames, or -1 for the whole window");
  if (!(options.input_window_s > 0)) throw std::invalid_argument("stream labels: the input window must be > 0 s");
  if (!std::isfinite(options.gesture_bias)) throw std::invalid_argument("stream labels: the gesture bias is not finite");
  if (!(options.switch_penalty >= 0) || !std::isfinite(options.switch_penalty))
    throw std::invalid_argument("stream labels: the switch penalty must be finite and >= 0");
  crf::check_gesture_amount(options.gesture_amount);
  if (options.gesture_amount != 0 && options.gesture_bias != 0)
    throw std::invalid_argument("stream labels: a gesture amount and a fixed gesture bias cannot both be given");
  if (!(options.gesture_window_s > 0)) throw std::invalid_argument("stream labels: the gesture window must be > 0 s");
  return model;
}

// Rows of the observation window a frame waits for.
long observation_wait(const CoverbalModel& model, const StreamLabelOptions& options) {
  const auto& obs = model.crf.observations.config();
  const long reach = std::max(0, obs.context - obs.lag);
  return options.observation_ahead < 0 ? reach : std::min<long>(reach, options.observation_ahead);
}

// The chain the stream decodes with: the model's, less switch_penalty on every change of label.
crf::ChainWeights stream_chain(const crf::ChainWeights& chain, double switch_penalty) {
  crf::ChainWeights c = chain;
  for (Eigen::Index i = 0; i < c.transition.rows(); ++i)
    for (Eigen::Index j = 0; j < c.transition.cols(); ++j)
      if (i != j) c.transition(i, j) -= switch_penalty;
  return c;
}

double latency_of(const CoverbalModel& model, const StreamLabelOptions& options, const audio::FeatureStream& stream) {
  return 0.5 / model.fps + stream.lookahead_seconds() +
         static_cast<double>(observation_wait(model, options) + options.crf_lag) / model.fps;
}

}  // namespace

LabelStream::LabelStream(const CoverbalModel& model, const StreamLabelOptions& options)
    : model_(checked(model, options)),
      options_(options),
      features_(stream_feature_config(model), options.features),
      inputs_(model.crf_input, static_cast<std::size_t>(std::max(1.0, std::round(options.input_window_s * model.fps)))),
      decoder_(stream_chain(model.crf.chain, options.switch_penalty), options.crf_lag) {
  latency_s_ = latency_of(model, options, features_);
  wait_ = observation_wait(model, options);
  const auto& obs = model.crf.observations;
  // A frame's window reaches lag + context rows back from it and wait_ rows ahead are what has arrived.
  ring_ = wait_ + std::max(0, obs.config().lag + obs.config().context) + 2;
  B_ = static_cast<long>(obs.base_dimension());
  base_.assign(static_cast<std::size_t>(ring_ * B_), 0.0);
  raw_.assign(static_cast<std::size_t>(inputs_.columns()), 0.0);
  previous_raw_ = raw_;
  const int K = model.crf.num_labels();
  unary_.assign(static_cast<std::size_t>(K), 0.0);
  bias_.assign(static_cast<std::size_t>(K), 0.0);
  if (options.gesture_bias != 0 && K > 1) {
    const Eigen::RowVectorXd g = crf::gesture_levels(K);
    for (int k = 0; k < K; ++k) bias_[static_cast<std::size_t>(k)] = options.gesture_bias * g(k);
    bias_now_ = options.gesture_bias;
  }
  if (options.gesture_amount != 0 && K > 1) {
    amount_rows_ = std::max(1L, std::lround(options.gesture_window_s * model.fps));
    amount_every_ = std::max(1L, std::lround(model.fps));
    amount_ring_.resize(amount_rows_, K);
    amount_window_.resize(amount_rows_, K);
  }
  window_.assign(static_cast<std::size_t>(obs.window_size()), nullptr);
  if (obs.input_dimension() != inputs_.columns())
    throw std::invalid_argument("stream labels: the model's CRF reads " + std::to_string(obs.input_dimension()) +
                                " columns, its input kind gives " + std::to_string(inputs_.columns()));
}

void LabelStream::score(long t, long newest, int64_t samples, std::vector<StreamedLabel>& out) {
  const auto& obs = model_.crf.observations;
  const long first = t - obs.config().lag - obs.config().context;
  for (std::size_t i = 0; i < window_.size(); ++i)
    window_[i] = base_row(std::clamp(first + static_cast<long>(i), 0L, newest));
  obs.unary_window(window_.data(), model_.crf.state_weights, unary_.data());
  if (amount_rows_ > 0) {  // the frame joins the speech so far; every second of frames the bias is solved again
    for (std::size_t k = 0; k < unary_.size(); ++k)
      amount_ring_(amount_seen_ % amount_rows_, static_cast<Eigen::Index>(k)) = unary_[k];
    if (amount_seen_++ % amount_every_ == 0) update_amount_bias();
  }
  for (std::size_t k = 0; k < unary_.size(); ++k) unary_[k] += bias_[k];
  int label = 0;
  if (decoder_.push(unary_.data(), &label)) out.push_back({decided_++, label, samples});
}

void LabelStream::update_amount_bias() {
  const long n = std::min(amount_seen_, amount_rows_);
  for (long i = 0; i < n; ++i)  // oldest first
    amount_window_.row(i) = amount_ring_.row((amount_seen_ - n + i) % amount_rows_);
  // Solved on the model's own chain, as offline solves it: on the decoder's (the switch penalty's) the amount moved
  // jfk.flac's share less than offline's does (-0.6 / 0.6: 0.103 / 0.945 of frames against offline's 0.0 / 1.0;
  // 0.024 / 1.000 this way).
  bias_now_ = crf::gesture_bias_for(amount_window_.topRows(n), options_.gesture_amount, model_.crf.chain,
                                    amount_inference_);
  const Eigen::RowVectorXd g = crf::gesture_levels(model_.crf.num_labels());
  for (std::size_t k = 0; k < bias_.size(); ++k) bias_[k] = bias_now_ * g(static_cast<Eigen::Index>(k));
}

void LabelStream::take_rows(bool ending, int64_t samples, std::vector<StreamedLabel>& out) {
  for (const audio::FeatureRow& row : rows_) {
    if (keep_) keep_->push_back(row);
    inputs_.push(row, raw_.data());
    model_.crf.observations.expand_row(raw_.data(), arrived_ > 0 ? previous_raw_.data() : nullptr, base_row(arrived_));
    std::swap(raw_, previous_raw_);
    ++arrived_;
    // Frame t is scored once row t + wait_ arrived.
    while (scored_ + wait_ < arrived_) {
      score(scored_, scored_ + wait_, samples, out);
      ++scored_;
    }
  }
  if (ending)
    for (; scored_ < arrived_; ++scored_) score(scored_, arrived_ - 1, samples, out);
}

void LabelStream::push(const float* samples, std::size_t n, std::vector<StreamedLabel>& out, const char* source) {
  rows_.clear();
  features_.push(samples, n, rows_, source);
  take_rows(false, features_.samples_pushed(), out);
}

void LabelStream::finish(std::vector<StreamedLabel>& out) {
  const int64_t samples = features_.samples_pushed();
  rows_.clear();
  features_.finish(rows_);
  take_rows(true, samples, out);
  tail_.clear();
  decoder_.finish(tail_);
  for (int label : tail_) out.push_back({decided_++, label, samples});
  arrived_ = scored_ = decided_ = 0;
}

const std::vector<StreamPreset>& stream_presets() {
  static const std::vector<StreamPreset> presets = [] {
    StreamLabelOptions low;
    low.features.pitch_lag = 1;
    low.features.activity_lag = 7;
    low.features.gap_hold_s = 0.325;
    low.crf_lag = 1;
    low.switch_penalty = 0.25;
    low.observation_ahead = 0;
    return std::vector<StreamPreset>{
        {"default", "a live character: labels 0.36 s behind the speech, poses at 30 fps 0.39 s (demo model)", StreamLabelOptions{}},
        {"low", "the lowest latency: labels 0.20 s behind the speech, poses at 30 fps 0.23 s; a few more label changes", low}};
  }();
  return presets;
}

StreamLabelOptions stream_preset(const std::string& name) {
  std::string names;
  for (const StreamPreset& p : stream_presets()) {
    if (name == p.name) return p.options;
    names += (names.empty() ? "" : ", ") + std::string(p.name);
  }
  throw std::invalid_argument("unknown stream preset '" + name + "' (presets: " + names + ")");
}

double stream_label_latency(const CoverbalModel& model, const StreamLabelOptions& options) {
  checked(model, options);
  return latency_of(model, options, audio::FeatureStream(stream_feature_config(model), options.features));
}

StreamLabels stream_speech_labels(const CoverbalModel& model, const std::string& path,
                                  const StreamLabelOptions& options, const Progress& progress) {
  LabelStream stream(model, options);
  const audio::FeatureConfig fc = stream_feature_config(model);
  auto source = audio::open_file_source(path, fc.analysis_rate);
  if (source->info().source_frames <= 0) throw InputError(path, "audio holds no samples");
  StreamLabels out;
  out.latency_s = stream.latency_seconds();
  stream.keep_rows(&out.features);
  const std::size_t chunk = static_cast<std::size_t>(std::lround(fc.hop_s * fc.analysis_rate));
  std::vector<float> buffer(chunk);
  std::vector<StreamedLabel> labels;
  const double expected = std::max(1.0, source->info().duration_s() * fc.analysis_rate);
  double pushed = 0;
  for (;;) {
    const std::size_t n = source->read(buffer.data(), chunk);
    if (n == 0) break;
    stream.push(buffer.data(), n, labels, path.c_str());
    pushed += static_cast<double>(n);
    progress.update(std::min(1.0, pushed / expected), "speech labels as a stream");
  }
  stream.finish(labels);
  if (out.features.empty()) throw InputError(path, "audio is shorter than one motion frame");
  for (const StreamedLabel& l : labels) {
    out.labels.push_back(l.label);
    out.decided_at.push_back(l.decided_at);
  }
  progress.update(1.0, "speech labels as a stream");
  return out;
}

}  // namespace coverbal::model
