// SPDX-License-Identifier: GPL-3.0-or-later
// The core's one sample-rate converter: libsamplerate's medium-quality sinc (97 dB stop band, pass band to ~90 %
// of Nyquist), used for files (audio/decode.h) and for streams (StreamResampler below, e.g. a 48 kHz microphone
// into audio/feature_stream.h's 16 kHz). The converter is time-aligned: output sample k is the signal at
// k / output_rate.
#pragma once

#include <cstddef>
#include <vector>

namespace coverbal::audio {

// libsamplerate's converter type (SRC_SINC_MEDIUM_QUALITY).
int resampler_converter();
// Throws std::invalid_argument unless both rates are finite and > 0 and output / input is in [1/256, 256].
void check_resample_rates(double input_rate, double output_rate);

// Mono samples pushed at input_rate come out at output_rate; with equal rates they pass through. The output does
// not depend on how the input is cut into pushes: the same samples a file of them gives through decode.h's
// reader (native/tests/test_audio_resampler.cpp). The converter holds back about held_samples() of output until
// more input arrives (its filter's half length), which a stream adds to its latency; finish() flushes them.
class StreamResampler {
 public:
  StreamResampler(double input_rate, double output_rate);
  ~StreamResampler();
  StreamResampler(const StreamResampler&) = delete;
  StreamResampler& operator=(const StreamResampler&) = delete;

  // Appends the converted samples that are ready to `out`.
  void push(const float* in, std::size_t n, std::vector<float>& out);
  // Ends the stream: appends the rest and resets for the next one.
  void finish(std::vector<float>& out);
  double ratio() const { return ratio_; }
  // Output samples still owed for the input pushed so far (input * ratio - output given), at most the filter's
  // reach once warmed up.
  double held_samples() const { return static_cast<double>(in_total_) * ratio_ - static_cast<double>(out_total_); }

 private:
  void run(const float* in, std::size_t n, bool end, std::vector<float>& out);
  double ratio_;
  bool passthrough_;
  void* state_ = nullptr;  // SRC_STATE
  std::vector<float> block_;
  long long in_total_ = 0, out_total_ = 0;
};

}  // namespace coverbal::audio
