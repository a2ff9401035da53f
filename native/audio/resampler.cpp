// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/resampler.h"

#include <samplerate.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coverbal::audio {

int resampler_converter() { return SRC_SINC_MEDIUM_QUALITY; }

void check_resample_rates(double input_rate, double output_rate) {
  if (!(std::isfinite(input_rate) && input_rate > 0 && std::isfinite(output_rate) && output_rate > 0))
    throw std::invalid_argument("sample rates must be finite and > 0");
  const double ratio = output_rate / input_rate;
  if (!(ratio >= 1.0 / 256 && ratio <= 256))
    throw std::invalid_argument("sample rate " + std::to_string(input_rate) + " Hz is out of the supported range");
}

StreamResampler::StreamResampler(double input_rate, double output_rate) {
  check_resample_rates(input_rate, output_rate);
  ratio_ = output_rate / input_rate;
  passthrough_ = std::abs(ratio_ - 1.0) < 1e-12;
  if (!passthrough_) {
    int err = 0;
    state_ = src_new(resampler_converter(), 1, &err);
    if (!state_) throw std::runtime_error(std::string("libsamplerate: ") + src_strerror(err));
    block_.resize(4096);
  }
}

StreamResampler::~StreamResampler() {
  if (state_) src_delete(static_cast<SRC_STATE*>(state_));
}

void StreamResampler::run(const float* in, std::size_t n, bool end, std::vector<float>& out) {
  auto* state = static_cast<SRC_STATE*>(state_);
  std::size_t used = 0;
  for (;;) {
    SRC_DATA d{};
    d.data_in = in + used;
    // In slices libsamplerate's long counts hold (32 bits on Windows).
    d.input_frames = static_cast<long>(std::min<std::size_t>(n - used, std::size_t{1} << 24));
    d.data_out = block_.data();
    d.output_frames = static_cast<long>(block_.size());
    d.end_of_input = end ? 1 : 0;
    d.src_ratio = ratio_;
    const int err = src_process(state, &d);
    if (err) throw std::runtime_error(std::string("libsamplerate: ") + src_strerror(err));
    used += static_cast<std::size_t>(d.input_frames_used);
    out.insert(out.end(), block_.begin(), block_.begin() + d.output_frames_gen);
    out_total_ += d.output_frames_gen;
    // Done when the input is used up and the converter gave all it could: room to spare in the block, or, at the
    // end of the input, nothing more at all (it drains its filter over several calls).
    if (used >= n && (end ? d.output_frames_gen == 0 : d.output_frames_gen < d.output_frames)) break;
  }
}

void StreamResampler::push(const float* in, std::size_t n, std::vector<float>& out) {
  in_total_ += static_cast<long long>(n);
  if (passthrough_) {
    out.insert(out.end(), in, in + n);
    out_total_ += static_cast<long long>(n);
    return;
  }
  run(in, n, false, out);
}

void StreamResampler::finish(std::vector<float>& out) {
  if (!passthrough_) {
    const float none = 0;  // libsamplerate gives nothing for a null input pointer, even with no input frames
    run(&none, 0, true, out);
    src_reset(static_cast<SRC_STATE*>(state_));
  }
  in_total_ = out_total_ = 0;
}

}  // namespace coverbal::audio
