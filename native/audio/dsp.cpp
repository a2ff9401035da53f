// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/dsp.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace coverbal::audio {

double lpc(const double* x, size_t n, int order, double* a) {
  // r[k] = sum_t x[t] x[t+k]
  double r[64];
  if (order < 1 || order > 62) throw std::invalid_argument("lpc: order must be in [1, 62]");
  for (int k = 0; k <= order; ++k) {
    // Four partial sums: breaks the floating-point dependency chain (about 3x faster, same result to rounding).
    const size_t uk = static_cast<size_t>(k);
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    size_t t = uk;
    for (; t + 4 <= n; t += 4) {
      s0 += x[t] * x[t - uk];
      s1 += x[t + 1] * x[t + 1 - uk];
      s2 += x[t + 2] * x[t + 2 - uk];
      s3 += x[t + 3] * x[t + 3 - uk];
    }
    for (; t < n; ++t) s0 += x[t] * x[t - uk];
    r[k] = (s0 + s1) + (s2 + s3);
  }
  for (int k = 0; k <= order; ++k) a[k] = 0;
  a[0] = 1;
  if (!(r[0] > 0)) return 0;
  r[0] *= 1 + 1e-9;
  double err = r[0];
  double tmp[64];
  for (int i = 1; i <= order; ++i) {
    double acc = r[i];
    for (int j = 1; j < i; ++j) acc += a[j] * r[i - j];
    const double k = -acc / err;
    for (int j = 1; j < i; ++j) tmp[j] = a[j] + k * a[i - j];
    for (int j = 1; j < i; ++j) a[j] = tmp[j];
    a[i] = k;
    err *= (1 - k * k);
    if (!(err > 0)) break;
  }
  return err;
}

void inverse_filter(const double* __restrict x, size_t n, const double* a, int order, double* __restrict e) {
  // Column order (one axpy per coefficient) so the compiler can vectorise; e must not alias x.
  for (size_t t = 0; t < n; ++t) e[t] = x[t];
  for (int k = 1; k <= order; ++k) {
    const double ak = a[k];
    const size_t uk = static_cast<size_t>(k);
    for (size_t t = uk; t < n; ++t) e[t] += ak * x[t - uk];
  }
}

std::vector<double> hann(size_t n) {
  std::vector<double> w(n);
  for (size_t i = 0; i < n; ++i)
    w[i] = 0.5 - 0.5 * std::cos(2 * M_PI * (static_cast<double>(i) + 0.5) / static_cast<double>(n));
  return w;
}

SlidingSignal::SlidingSignal(SampleSource& source, int64_t lookback)
    : source_(source), lookback_(lookback), buffer_start_(0) {
  buffer_.reserve(static_cast<size_t>(3 * lookback + 65536));
}

void SlidingSignal::ensure(int64_t index) {
  constexpr size_t kRead = 16384;
  while (!ended_ && loaded_end_ <= index) {
    const size_t old = buffer_.size();
    buffer_.resize(old + kRead);
    const size_t got = source_.read(buffer_.data() + old, kRead);
    buffer_.resize(old + got);
    loaded_end_ += static_cast<int64_t>(got);
    if (got == 0) ended_ = true;
  }
}

const float* SlidingSignal::span(int64_t begin, int64_t end) {
  if (end < begin) throw std::invalid_argument("SlidingSignal::span: end < begin");
  ensure(end - 1);
  // Drop what no later request can need (at most once per lookback so the shift stays amortised).
  const int64_t keep_from = begin - lookback_;
  if (keep_from > buffer_start_ + lookback_ && keep_from > 0) {
    const int64_t drop = std::min<int64_t>(keep_from, loaded_end_) - buffer_start_;
    if (drop > 0) {
      buffer_.erase(buffer_.begin(), buffer_.begin() + drop);
      buffer_start_ += drop;
    }
  }
  if (begin < buffer_start_ && buffer_start_ > 0) throw std::logic_error("SlidingSignal::span: request moved back beyond lookback");
  // Fast path: entirely inside loaded samples.
  if (begin >= buffer_start_ && end <= loaded_end_) return buffer_.data() + (begin - buffer_start_);
  // Slow path (signal edges): copy with zero padding into scratch.
  scratch_.assign(static_cast<size_t>(end - begin), 0.0f);
  for (int64_t i = std::max(begin, buffer_start_); i < std::min(end, loaded_end_); ++i)
    scratch_[static_cast<size_t>(i - begin)] = buffer_[static_cast<size_t>(i - buffer_start_)];
  return scratch_.data();
}

}  // namespace coverbal::audio
