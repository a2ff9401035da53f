// SPDX-License-Identifier: GPL-3.0-or-later
// RealFft on Eigen's FFT module (COVERBAL_FFT=eigen) with its bundled KISS FFT implementation: header-only,
// the same on every platform. For n divisible by 4 KISS computes the real transform as a complex transform of
// n/2 points plus a twiddle pass. The twiddles and factorisation are made at construction (one forward and one
// inverse on zeros), so forward/inverse allocate nothing.
#include <unsupported/Eigen/FFT>

#include <stdexcept>
#include <vector>

#include "audio/dsp.h"

namespace coverbal::audio {

struct RealFft::Plan {
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;  // [n/2+1]: inverse's private copy (its input is const)
};

RealFft::RealFft(int n) : n_(n) {
  if (n < 2) throw std::invalid_argument("RealFft: size must be >= 2");
  plan_ = std::make_unique<Plan>();
  plan_->fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);  // forward writes bins 0..n/2 only
  plan_->fft.SetFlag(Eigen::FFT<double>::Unscaled);      // inverse without the 1/n
  plan_->spectrum.assign(static_cast<size_t>(n / 2 + 1), {0.0, 0.0});
  std::vector<double> zeros(static_cast<size_t>(n), 0.0);
  plan_->fft.fwd(plan_->spectrum.data(), zeros.data(), n);  // builds the plans now, not in the first frame
  plan_->fft.inv(zeros.data(), plan_->spectrum.data(), n);
}

RealFft::~RealFft() = default;

void RealFft::forward(const double* in, std::complex<double>* out) { plan_->fft.fwd(out, in, n_); }

void RealFft::inverse(const std::complex<double>* in, double* out) {
  // Same convention as FFTW's c2r: the imaginary parts of the DC and Nyquist bins do not exist in a real
  // signal's spectrum and are dropped.
  const size_t half = static_cast<size_t>(n_ / 2);
  std::copy(in, in + half + 1, plan_->spectrum.begin());
  plan_->spectrum[0].imag(0.0);
  if (n_ % 2 == 0) plan_->spectrum[half].imag(0.0);
  plan_->fft.inv(out, plan_->spectrum.data(), n_);
}

const char* RealFft::backend() { return "eigen"; }

}  // namespace coverbal::audio
