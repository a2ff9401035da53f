// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/spectral.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "audio/dsp.h"

namespace coverbal::audio {
namespace {
double hz_to_mel(double hz) { return 2595.0 * std::log10(1.0 + hz / 700.0); }
double mel_to_hz(double mel) { return 700.0 * (std::pow(10.0, mel / 2595.0) - 1.0); }
}  // namespace

PeakSlopeAnalyzer::PeakSlopeAnalyzer(double rate, int block)
    : block_(block),
      // 3 tau of the widest (250 Hz) wavelet: tau_5 = rate / (2 * 250) samples.
      margin_(static_cast<int>(std::ceil(3.0 * rate / (2.0 * 250.0)))),
      fft_(next_pow2(block + 2 * margin_)) {
  if (rate < 16000) throw std::invalid_argument("peak slope needs an analysis rate of at least 16 kHz");
  const int n = fft_.size();
  x_.assign(static_cast<size_t>(n), 0.0);
  y_.assign(static_cast<size_t>(n), 0.0);
  X_.resize(static_cast<size_t>(n / 2 + 1));
  Y_.resize(X_.size());
  std::vector<double> kernel(static_cast<size_t>(n));
  std::vector<std::complex<double>> K(X_.size());
  for (int band = 0; band < kPeakSlopeBands; ++band) {
    const double f = 8000.0 / std::pow(2.0, band);
    const double tau = rate / (2.0 * f);  // samples
    std::fill(kernel.begin(), kernel.end(), 0.0);
    for (int t = -margin_; t <= margin_; ++t) {
      const double g = -std::cos(2 * M_PI * f * t / rate) * std::exp(-0.5 * (t / tau) * (t / tau));
      kernel[static_cast<size_t>((t + n) % n)] += g;  // centred on index 0 (circularly): zero-phase filter
    }
    fft_.forward(kernel.data(), K.data());
    std::vector<double> spectrum(K.size());
    for (size_t k = 0; k < K.size(); ++k) spectrum[k] = K[k].real();  // even kernel: real spectrum
    kernel_spectra_.push_back(std::move(spectrum));
  }
}

void PeakSlopeAnalyzer::analyze(const float* segment, float* band_max) {
  const int len = segment_length();
  for (int i = 0; i < len; ++i) x_[static_cast<size_t>(i)] = segment[i];
  fft_.forward(x_.data(), X_.data());
  const double inv_n = 1.0 / fft_.size();
  for (int band = 0; band < kPeakSlopeBands; ++band) {
    const std::vector<double>& G = kernel_spectra_[static_cast<size_t>(band)];
    for (size_t k = 0; k < X_.size(); ++k) Y_[k] = X_[k] * G[k];
    fft_.inverse(Y_.data(), y_.data());
    // Outputs [margin, margin + block) saw only real samples (no circular wrap): kernel half-width = margin.
    double m = 0;
    for (int t = margin_; t < margin_ + block_; ++t) m = std::max(m, std::abs(y_[static_cast<size_t>(t)]));
    band_max[band] = static_cast<float>(m * inv_n);
  }
}

double peak_slope(const float* band_max) {
  // x = octave number upwards from 250 Hz: band index i (8 kHz = 0) -> x = 5 - i.
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (int i = 0; i < kPeakSlopeBands; ++i) {
    const double x = kPeakSlopeBands - 1 - i;
    const double y = std::log10(std::max(1e-9, static_cast<double>(band_max[i])));
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double n = kPeakSlopeBands;
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

SpectralShapeAnalyzer::SpectralShapeAnalyzer(double rate, double window_s, int bands, double low_hz, double high_hz)
    : window_(static_cast<int>(std::lround(window_s * rate))), bands_(bands), fft_(next_pow2(window_)) {
  if (bands < 2) throw std::invalid_argument("SpectralShapeAnalyzer: need at least 2 bands");
  if (!(low_hz >= 0 && high_hz > low_hz && high_hz <= rate / 2))
    throw std::invalid_argument("SpectralShapeAnalyzer: need 0 <= low_hz < high_hz <= rate / 2");
  hann_ = hann(static_cast<size_t>(window_));
  for (double w : hann_) hann_sum_ += w;
  x_.assign(static_cast<size_t>(fft_.size()), 0.0);
  X_.resize(static_cast<size_t>(fft_.size() / 2 + 1));
  const double bin_hz = rate / fft_.size();
  const double mlo = hz_to_mel(low_hz), mhi = hz_to_mel(high_hz);
  for (int b = 0; b < bands; ++b) {
    const double lo = mel_to_hz(mlo + (mhi - mlo) * b / (bands + 1));
    const double mid = mel_to_hz(mlo + (mhi - mlo) * (b + 1) / (bands + 1));
    const double hi = mel_to_hz(mlo + (mhi - mlo) * (b + 2) / (bands + 1));
    const int first = static_cast<int>(std::ceil(lo / bin_hz));
    const int last = std::min(static_cast<int>(std::floor(hi / bin_hz)), fft_.size() / 2);
    std::vector<double> w;
    for (int k = first; k <= last; ++k) {
      const double f = k * bin_hz;
      w.push_back(f <= mid ? (f - lo) / (mid - lo) : (hi - f) / (hi - mid));
    }
    if (w.empty()) {  // narrow low band: take the nearest bin
      const int k = std::min(static_cast<int>(std::lround(mid / bin_hz)), fft_.size() / 2);
      bin_begin_.push_back(k);
      w.push_back(1.0);
    } else {
      bin_begin_.push_back(first);
    }
    bin_end_.push_back(bin_begin_.back() + static_cast<int>(w.size()));
    bin_weight_.push_back(std::move(w));
  }
}

double SpectralShapeAnalyzer::analyze(const float* segment, float* band_energy) {
  double mean = 0;
  for (int i = 0; i < window_; ++i) mean += segment[i];
  mean /= window_;
  double energy = 0;
  for (int i = 0; i < window_; ++i) {
    const double v = segment[i] - mean;
    energy += hann_[static_cast<size_t>(i)] * v * v;
    x_[static_cast<size_t>(i)] = hann_[static_cast<size_t>(i)] * v;
  }
  fft_.forward(x_.data(), X_.data());
  for (int b = 0; b < bands_; ++b) {
    double e = 0;
    const std::vector<double>& w = bin_weight_[static_cast<size_t>(b)];
    for (int k = bin_begin_[static_cast<size_t>(b)]; k < bin_end_[static_cast<size_t>(b)]; ++k)
      e += w[static_cast<size_t>(k - bin_begin_[static_cast<size_t>(b)])] * std::norm(X_[static_cast<size_t>(k)]);
    band_energy[b] = static_cast<float>(e);
  }
  return std::sqrt(energy / hann_sum_);
}

double spectral_stationarity(const float* a, const float* b, int bands) {
  double sa = 0, sb = 0;
  for (int i = 0; i < bands; ++i) {
    sa += a[i];
    sb += b[i];
  }
  const double tiny = 1e-20;
  if (sa <= tiny && sb <= tiny) return 1.0;
  if (sa <= tiny || sb <= tiny) return 0.0;
  double s = 0;
  for (int i = 0; i < bands; ++i) s += std::sqrt(static_cast<double>(a[i]) * b[i]);
  return std::clamp(s / std::sqrt(sa * sb), 0.0, 1.0);
}

}  // namespace coverbal::audio
