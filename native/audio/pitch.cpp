// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/pitch.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "audio/dsp.h"

namespace coverbal::audio {
PitchAnalyzer::PitchAnalyzer(const PitchConfig& config, double rate)
    : config_(config),
      rate_(rate),
      window_(static_cast<int>(std::lround(config.window_s * rate))),
      min_lag_(std::max(2, static_cast<int>(std::floor(rate / config.max_hz)))),
      max_lag_(static_cast<int>(std::ceil(rate / config.min_hz))),
      segment_length_(window_ + max_lag_ + 2),
      fft_(next_pow2(segment_length_)) {
  if (!(config.min_hz > 0 && config.max_hz > config.min_hz * 1.5))
    throw std::invalid_argument("PitchConfig: need 0 < min_hz and max_hz > 1.5 min_hz");
  if (window_ < 16) throw std::invalid_argument("PitchConfig: window_s too short");
  const int n = fft_.size();
  x_.assign(static_cast<size_t>(n), 0.0);
  y_.assign(static_cast<size_t>(n), 0.0);
  corr_.assign(static_cast<size_t>(n), 0.0);
  X_.resize(static_cast<size_t>(n / 2 + 1));
  Y_.resize(static_cast<size_t>(n / 2 + 1));
  prefix_.assign(static_cast<size_t>(segment_length_ + 1), 0.0);
  cmndf_.assign(static_cast<size_t>(max_lag_ + 2), 1.0);
}

void PitchAnalyzer::analyze(const float* segment, PitchFrame& out) {
  out.count = 0;
  const int L = segment_length_;
  double mean = 0;
  for (int i = 0; i < L; ++i) mean += segment[i];
  mean /= L;
  float peak = 0;
  for (int i = 0; i < L; ++i) {
    x_[static_cast<size_t>(i)] = segment[i] - mean;
    peak = std::max(peak, std::abs(static_cast<float>(x_[static_cast<size_t>(i)])));
  }
  out.local_peak = peak;
  // prefix_[i] = sum_{j<i} x_j^2
  for (int i = 0; i < L; ++i) prefix_[static_cast<size_t>(i + 1)] = prefix_[static_cast<size_t>(i)] + x_[static_cast<size_t>(i)] * x_[static_cast<size_t>(i)];
  const double e0 = prefix_[static_cast<size_t>(window_)];
  if (!(e0 > 1e-10 * window_)) return;  // digital silence: no candidates
  // r(tau) = sum_{j<W} x_j x_{j+tau} = IFFT(conj(FFT(x[0..W))) * FFT(x))(tau); no wrap since tau + W < n.
  std::fill(y_.begin(), y_.end(), 0.0);
  std::copy(x_.begin(), x_.begin() + window_, y_.begin());
  fft_.forward(x_.data(), X_.data());
  fft_.forward(y_.data(), Y_.data());
  for (size_t k = 0; k < X_.size(); ++k) X_[k] *= std::conj(Y_[k]);
  fft_.inverse(X_.data(), corr_.data());
  const double inv_n = 1.0 / fft_.size();
  // d(tau) = e(0) + e(tau) - 2 r(tau); d'(tau) = d(tau) tau / sum_{k=1..tau} d(k)   (YIN steps 2-3)
  double running = 0;
  cmndf_[0] = 1;
  const int last = max_lag_ + 1;
  for (int tau = 1; tau <= last; ++tau) {
    const double etau = prefix_[static_cast<size_t>(tau + window_)] - prefix_[static_cast<size_t>(tau)];
    const double d = std::max(0.0, e0 + etau - 2 * corr_[static_cast<size_t>(tau)] * inv_n);
    running += d;
    cmndf_[static_cast<size_t>(tau)] = running > 0 ? d * tau / running : 1.0;
  }
  // Local minima in [min_lag, max_lag], parabolic refinement; keep the strongest kMaxPitchCandidates.
  struct Cand {
    float f, s;
  };
  Cand best[kMaxPitchCandidates];
  int count = 0;
  for (int tau = std::max(min_lag_, 2); tau <= max_lag_; ++tau) {
    const double a = cmndf_[static_cast<size_t>(tau - 1)], b = cmndf_[static_cast<size_t>(tau)],
                 c = cmndf_[static_cast<size_t>(tau + 1)];
    if (!(b <= a && b < c)) continue;
    double shift = 0, value = b;
    const double denom = a - 2 * b + c;
    if (denom > 0) {
      shift = std::clamp(0.5 * (a - c) / denom, -0.5, 0.5);
      value = b - 0.25 * (a - c) * shift;
    }
    const double period = tau + shift;
    const double strength =
        1.0 - value - config_.octave_cost * std::log2(config_.min_hz * period / rate_);
    if (1.0 - value < 0.1) continue;  // hardly periodic at all: not worth a state
    Cand cand{static_cast<float>(rate_ / period), static_cast<float>(strength)};
    if (count < kMaxPitchCandidates) {
      best[count++] = cand;
    } else {
      int weakest = 0;
      for (int i = 1; i < count; ++i)
        if (best[i].s < best[weakest].s) weakest = i;
      if (cand.s > best[weakest].s) best[weakest] = cand;
    }
  }
  for (int i = 0; i < count; ++i) {
    out.freq[i] = best[i].f;
    out.strength[i] = best[i].s;
  }
  out.count = static_cast<uint8_t>(count);
}

PitchTracker::PitchTracker(const PitchConfig& config, double hop_s, long lag) : config_(config), lag_(lag) {
  if (!(hop_s > 0)) throw std::invalid_argument("PitchTracker: hop_s must be > 0");
  if (lag < 0) throw std::invalid_argument("PitchTracker: lag must be >= 0 frames");
  const double time_correction = 0.01 / hop_s;
  vuc_ = config.voiced_unvoiced_cost * time_correction;
  ojc_ = config.octave_jump_cost * time_correction;
  ring_ = static_cast<long long>(lag) + 2;  // the frames to trace back through, and the previous one
  frames_.resize(static_cast<std::size_t>(ring_));
  back_.assign(static_cast<std::size_t>(ring_) * kStates, 0);
  std::fill(score_, score_ + kStates, 0.0);
}

int PitchTracker::best_state() const {
  int s = 0;
  for (int i = 1; i < kStates; ++i)
    if (score_[i] > score_[s]) s = i;
  return s;
}

float PitchTracker::f0_of(long long frame, int state) const {
  return state == 0 ? 0.0f : frames_[slot(frame)].freq[state - 1];
}

bool PitchTracker::push(const PitchFrame& frame, double peak, float* f0) {
  const double vt = config_.voicing_threshold;
  const double ratio = peak > 0 ? frame.local_peak / peak : 0.0;
  const double unvoiced = vt + std::max(0.0, 2.0 - ratio / (config_.silence_threshold / (1.0 + vt)));
  const double minus_inf = -std::numeric_limits<double>::infinity();
  frames_[slot(pushed_)] = frame;
  if (pushed_ == 0) {
    for (int s = 0; s < kStates; ++s) score_[s] = s > frame.count ? minus_inf : s == 0 ? unvoiced : frame.strength[s - 1];
  } else {
    const PitchFrame& a = frames_[slot(pushed_ - 1)];
    uint8_t* back = back_.data() + slot(pushed_) * kStates;
    double cur[kStates];
    for (int s = 0; s < kStates; ++s) {
      if (s > frame.count) {
        cur[s] = minus_inf;
        continue;
      }
      double best = minus_inf;
      int arg = 0;
      for (int p = 0; p <= a.count; ++p) {
        double cost;
        if (p == 0 && s == 0) cost = 0;
        else if (p == 0 || s == 0) cost = vuc_;
        else cost = ojc_ * std::abs(std::log2(static_cast<double>(a.freq[p - 1]) / frame.freq[s - 1]));
        const double v = score_[p] - cost;
        if (v > best) {
          best = v;
          arg = p;
        }
      }
      cur[s] = best + (s == 0 ? unvoiced : frame.strength[s - 1]);
      back[s] = static_cast<uint8_t>(arg);
    }
    std::copy(cur, cur + kStates, score_);
  }
  ++pushed_;
  if (pushed_ - 1 - lag_ < decided_) return false;
  int s = best_state();
  for (long k = 0; k < lag_; ++k) s = back_[slot(pushed_ - 1 - k) * kStates + static_cast<std::size_t>(s)];
  *f0 = f0_of(pushed_ - 1 - lag_, s);
  ++decided_;
  return true;
}

void PitchTracker::finish(std::vector<float>& out) {
  const long long left = pushed_ - decided_;
  if (left > 0) {
    const std::size_t first = out.size();
    out.resize(first + static_cast<std::size_t>(left));
    int s = best_state();
    for (long long k = 0; k < left; ++k) {  // newest first
      const long long frame = pushed_ - 1 - k;
      out[first + static_cast<std::size_t>(left - 1 - k)] = f0_of(frame, s);
      s = back_[slot(frame) * kStates + static_cast<std::size_t>(s)];
    }
  }
  reset();
}

std::vector<float> track_pitch(const std::vector<PitchFrame>& frames, double global_peak, const PitchConfig& config,
                               double hop_s) {
  std::vector<float> f0;
  f0.reserve(frames.size());
  PitchTracker tracker(config, hop_s, static_cast<long>(frames.size()));
  float unused = 0;
  for (const PitchFrame& frame : frames) tracker.push(frame, global_peak, &unused);
  tracker.finish(f0);
  return f0;
}

}  // namespace coverbal::audio
