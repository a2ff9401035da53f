// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/stream_labels.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "audio/decode.h"
#include "common/error.h"
#include "model/crf_input_stream.h"

namespace coverbal::model {

namespace {

audio::FeatureConfig stream_feature_config(const CoverbalModel& model) {
  audio::FeatureConfig fc = model.features;
  fc.fps = model.fps;
  return fc;
}

void check(const CoverbalModel& model, const StreamLabelOptions& options) {
  if (!model.has_speech_model)
    throw std::invalid_argument("this model has no speech model (trained from motion only): nothing to stream");
  if (options.crf_lag < 0) throw std::invalid_argument("stream labels: the CRF lag must be >= 0 frames");
  if (options.observation_ahead < -1)
    throw std::invalid_argument("stream labels: observation_ahead must be >= 0 frames, or -1 for the whole window");
  if (!(options.input_window_s > 0)) throw std::invalid_argument("stream labels: the input window must be > 0 s");
  if (!std::isfinite(options.gesture_bias)) throw std::invalid_argument("stream labels: the gesture bias is not finite");
}

// Rows of the observation window a frame waits for.
int observation_wait(const CoverbalModel& model, const StreamLabelOptions& options) {
  const auto& obs = model.crf.observations.config();
  const int reach = std::max(0, obs.context - obs.lag);
  return options.observation_ahead < 0 ? reach : std::min(reach, options.observation_ahead);
}

double latency_of(const CoverbalModel& model, const StreamLabelOptions& options, const audio::FeatureStream& stream) {
  return 0.5 / model.fps + stream.lookahead_seconds() + (observation_wait(model, options) + options.crf_lag) / model.fps;
}

}  // namespace

double stream_label_latency(const CoverbalModel& model, const StreamLabelOptions& options) {
  check(model, options);
  return latency_of(model, options, audio::FeatureStream(stream_feature_config(model), options.features));
}

StreamLabels stream_speech_labels(const CoverbalModel& model, const std::string& path,
                                  const StreamLabelOptions& options, const Progress& progress) {
  check(model, options);
  const audio::FeatureConfig fc = stream_feature_config(model);
  auto source = audio::open_file_source(path, fc.analysis_rate);
  if (source->info().source_frames <= 0) throw InputError(path, "audio holds no samples");
  audio::FeatureStream stream(fc, options.features);
  StreamLabels out;
  out.latency_s = latency_of(model, options, stream);
  const std::size_t chunk = static_cast<std::size_t>(std::lround(fc.hop_s * fc.analysis_rate));
  std::vector<float> buffer(chunk);
  const double expected = std::max(1.0, source->info().duration_s() * fc.analysis_rate);
  double pushed = 0;
  for (;;) {
    const std::size_t n = source->read(buffer.data(), chunk);
    if (n == 0) break;
    stream.push(buffer.data(), n, out.features, path.c_str());
    pushed += static_cast<double>(n);
    progress.update(0.9 * std::min(1.0, pushed / expected), "speech labels as a stream");
  }
  stream.finish(out.features);
  if (out.features.empty()) throw InputError(path, "audio is shorter than one motion frame");
  CrfInputStream inputs(model.crf_input,
                        static_cast<std::size_t>(std::max(1.0, std::round(options.input_window_s * model.fps))));
  Eigen::MatrixXd x(static_cast<Eigen::Index>(out.features.size()), inputs.columns());
  std::vector<double> row(static_cast<std::size_t>(inputs.columns()));
  for (std::size_t t = 0; t < out.features.size(); ++t) {
    inputs.push(out.features[t], row.data());
    for (int c = 0; c < inputs.columns(); ++c) x(static_cast<Eigen::Index>(t), c) = row[static_cast<std::size_t>(c)];
  }
  // Each frame's unary scores from the rows that have arrived when it is scored: `wait` rows past it.
  const Eigen::MatrixXd base = model.crf.observations.expand(x);
  const Eigen::Index T = x.rows(), wait = observation_wait(model, options);
  crf::FrameMatrix unary(T, model.crf.num_labels());
  for (Eigen::Index t = 0; t < T; ++t)
    model.crf.observations.unary_at(base, model.crf.state_weights, t, std::min(T - 1, t + wait), unary.row(t).data());
  out.labels = model.crf.decode_fixed_lag(std::move(unary), options.crf_lag, options.gesture_bias);
  progress.update(1.0, "speech labels as a stream");
  return out;
}

}  // namespace coverbal::model
