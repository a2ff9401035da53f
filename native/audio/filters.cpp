// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/filters.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "audio/dsp.h"

namespace coverbal::audio {
namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

std::vector<Biquad> butterworth4(double f, double rate, bool high_pass) {
  std::vector<Biquad> out;
  const double w0 = 2 * kPi * f / rate, c = std::cos(w0), s = std::sin(w0);
  for (double q : {1 / (2 * std::cos(kPi / 8)), 1 / (2 * std::cos(3 * kPi / 8))}) {
    const double alpha = s / (2 * q), a0 = 1 + alpha;
    const double b0 = high_pass ? (1 + c) / 2 : (1 - c) / 2;
    const double b1 = high_pass ? -(1 + c) : 1 - c;
    out.push_back({b0 / a0, b1 / a0, b0 / a0, -2 * c / a0, (1 - alpha) / a0});
  }
  return out;
}

FirstOrder::FirstOrder(double pole_hz, double zero_hz, double rate) {
  const double k = 2 * rate;
  const double wp = k * std::tan(kPi * pole_hz / rate), wz = k * std::tan(kPi * zero_hz / rate);
  b0 = (k + wz) / (k + wp);
  b1 = (wz - k) / (k + wp);
  a1 = (wp - k) / (k + wp);
}

std::vector<float> convolve(const std::vector<float>& x, const std::vector<float>& h) {
  std::vector<float> y(x.size(), 0.0f);
  if (x.empty() || h.empty()) return y;
  const int fft = std::max(next_pow2(2 * static_cast<long>(h.size())), 1024);
  const size_t block = static_cast<size_t>(fft) - h.size() + 1;
  RealFft transform(fft);
  const size_t bins = static_cast<size_t>(fft / 2 + 1);
  std::vector<double> buf(static_cast<size_t>(fft), 0.0), out(static_cast<size_t>(fft));
  std::vector<std::complex<double>> H(bins), X(bins);
  std::copy(h.begin(), h.end(), buf.begin());
  transform.forward(buf.data(), H.data());
  std::vector<double> acc(x.size() + static_cast<size_t>(fft), 0.0);
  for (size_t b = 0; b < x.size(); b += block) {
    const size_t e = std::min(x.size(), b + block);
    std::fill(buf.begin(), buf.end(), 0.0);
    std::copy(x.begin() + static_cast<std::ptrdiff_t>(b), x.begin() + static_cast<std::ptrdiff_t>(e), buf.begin());
    transform.forward(buf.data(), X.data());
    for (size_t k = 0; k < bins; ++k) X[k] *= H[k];
    transform.inverse(X.data(), out.data());
    for (size_t i = 0; i < static_cast<size_t>(fft); ++i) acc[b + i] += out[i] / fft;
  }
  for (size_t i = 0; i < x.size(); ++i) y[i] = static_cast<float>(acc[i]);
  return y;
}

}  // namespace coverbal::audio
