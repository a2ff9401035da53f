// SPDX-License-Identifier: GPL-3.0-or-later
// Small DSP building blocks shared by the feature analysers: a reusable real FFT, linear
// prediction (autocorrelation method + Levinson-Durbin), FIR inverse filtering, and a sliding sample window
// over a streamed signal.
#pragma once

#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "audio/decode.h"

namespace coverbal::audio {

// Real FFT of a fixed size n (any n >= 2), planned once at construction; an instance is used by one thread at
// a time, distinct instances run concurrently. forward: in [n] -> out [n/2+1] (X[k] = sum_t x[t] e^{-2 pi i k t/n});
// inverse: in [n/2+1] -> out [n], unnormalised (inverse(forward(x)) = n * x). The imaginary parts of in[0] and,
// for even n, in[n/2] are ignored by inverse.
//
// Two implementations behind this one interface, chosen at build time (CMake COVERBAL_FFT, see
// docs/platforms.md): FFTW 3 (audio/fft_fftw.cpp; plan creation serialised, FFTW's planner is not thread-safe)
// and Eigen's FFT module with its built-in KISS FFT (audio/fft_eigen.cpp; header-only, every platform). Both
// agree to rounding (native/tests/test_audio_fft.cpp checks each against the direct DFT).
class RealFft {
 public:
  explicit RealFft(int n);
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;
  int size() const { return n_; }
  void forward(const double* in, std::complex<double>* out);
  void inverse(const std::complex<double>* in, double* out);
  // The implementation compiled in: "fftw" or "eigen".
  static const char* backend();

 private:
  struct Plan;
  int n_;
  std::unique_ptr<Plan> plan_;
};

// Linear prediction coefficients a[0..order] (a[0] = 1) of x[0..n) by the autocorrelation method with
// Levinson-Durbin: the predictor x[t] ~ -sum_{k>=1} a[k] x[t-k] minimising the squared error over the
// (already windowed) frame. A tiny white-noise correction (1e-9 of r[0]) keeps the recursion stable on
// silent or pure-tone frames. Returns the final prediction error power (r[0]=0 gives a = [1, 0...]).
double lpc(const double* x, size_t n, int order, double* a);

// FIR inverse filter e[t] = sum_{k=0..order} a[k] x[t-k] for t in [0, n), with x[t<0] = 0; e must not alias x.
void inverse_filter(const double* x, size_t n, const double* a, int order, double* e);

// Hann window w[i] = 0.5 - 0.5 cos(2 pi (i + 0.5) / n), i in [0, n) (symmetric, no zero end points).
std::vector<double> hann(size_t n);

// The smallest power of two >= n (1 for n <= 1): FFT sizes.
inline int next_pow2(long n) {
  int p = 1;
  while (p < n) p *= 2;
  return p;
}

// Sequential random access to a streamed signal: span(begin, end) returns a pointer to samples
// [begin, end) (absolute indices, begin may be negative, zeros outside the signal). Requests must move
// forward (begin never less than an earlier begin minus `lookback`); memory stays about `lookback` +
// the longest span.
class SlidingSignal {
 public:
  SlidingSignal(SampleSource& source, int64_t lookback);
  const float* span(int64_t begin, int64_t end);
  // Samples read so far; once ended() it is the signal's total length.
  int64_t available() const { return loaded_end_; }
  bool ended() const { return ended_; }
  // Reads ahead until `index` is loaded or the stream ends.
  void ensure(int64_t index);

 private:
  SampleSource& source_;
  int64_t lookback_;
  std::vector<float> buffer_;  // holds samples [buffer_start_, buffer_start_ + size)
  int64_t buffer_start_;
  int64_t loaded_end_ = 0;     // first absolute index not yet read from the source
  bool ended_ = false;
  std::vector<float> scratch_;  // zero-padded copies at the signal edges
};

}  // namespace coverbal::audio
