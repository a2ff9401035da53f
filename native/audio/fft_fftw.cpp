// SPDX-License-Identifier: GPL-3.0-or-later
// RealFft on FFTW 3 (COVERBAL_FFT=fftw): plans made once per size with FFTW_ESTIMATE; execution on private
// aligned buffers, so the caller's arrays need no alignment and c2r's destruction of its input stays inside.
#include <fftw3.h>

#include <cstring>
#include <mutex>
#include <stdexcept>

#include "audio/dsp.h"

namespace coverbal::audio {
namespace {
std::mutex& planner_mutex() {  // FFTW's planner is not thread-safe; fftw_execute on distinct plans is
  static std::mutex m;
  return m;
}
}  // namespace

struct RealFft::Plan {
  double* real = nullptr;           // [n]
  fftw_complex* complex = nullptr;  // [n/2+1]
  fftw_plan forward = nullptr;
  fftw_plan inverse = nullptr;
};

RealFft::RealFft(int n) : n_(n) {
  if (n < 2) throw std::invalid_argument("RealFft: size must be >= 2");
  plan_ = std::make_unique<Plan>();
  std::lock_guard<std::mutex> lock(planner_mutex());
  plan_->real = fftw_alloc_real(static_cast<size_t>(n));
  plan_->complex = fftw_alloc_complex(static_cast<size_t>(n / 2 + 1));
  plan_->forward = fftw_plan_dft_r2c_1d(n, plan_->real, plan_->complex, FFTW_ESTIMATE);
  plan_->inverse = fftw_plan_dft_c2r_1d(n, plan_->complex, plan_->real, FFTW_ESTIMATE);
}

RealFft::~RealFft() {
  std::lock_guard<std::mutex> lock(planner_mutex());
  fftw_destroy_plan(plan_->forward);
  fftw_destroy_plan(plan_->inverse);
  fftw_free(plan_->real);
  fftw_free(plan_->complex);
}

void RealFft::forward(const double* in, std::complex<double>* out) {
  std::memcpy(plan_->real, in, sizeof(double) * static_cast<size_t>(n_));
  fftw_execute(plan_->forward);
  std::memcpy(static_cast<void*>(out), plan_->complex, sizeof(fftw_complex) * static_cast<size_t>(n_ / 2 + 1));
}

void RealFft::inverse(const std::complex<double>* in, double* out) {
  std::memcpy(plan_->complex, static_cast<const void*>(in), sizeof(fftw_complex) * static_cast<size_t>(n_ / 2 + 1));
  fftw_execute(plan_->inverse);  // c2r destroys its input: it works on our copy
  std::memcpy(out, plan_->real, sizeof(double) * static_cast<size_t>(n_));
}

const char* RealFft::backend() { return "fftw"; }

}  // namespace coverbal::audio
