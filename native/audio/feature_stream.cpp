// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/feature_stream.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "common/error.h"

namespace coverbal::audio {

namespace {

constexpr long kMaxLag = 1000000;  // analysis frames (2.8 h): the rings are sized by the lags

long frames_of(double seconds, double hop_s) { return std::max(1L, static_cast<long>(std::lround(seconds / hop_s))); }

// The stream's settings, checked (with the FeatureConfig, as compute_features checks it) before any member is
// sized by them.
const FeatureStreamConfig& checked(const FeatureConfig& config, const FeatureStreamConfig& stream) {
  check_feature_config(config);
  if (config.stationarity_bands > 256) throw std::invalid_argument("FeatureConfig: at most 256 stationarity bands");
  if (stream.pitch_lag < 0 || stream.pitch_lag > kMaxLag || stream.activity_lag < 0 || stream.activity_lag > kMaxLag)
    throw std::invalid_argument("FeatureStreamConfig: lags must be in [0, " + std::to_string(kMaxLag) + "] frames");
  if (!(stream.level_window_s > 0 && stream.level_window_s <= 36000) ||
      !(stream.calibration_window_s > 0 && stream.calibration_window_s <= 36000))
    throw std::invalid_argument("FeatureStreamConfig: level and calibration windows must be in (0, 36000] s");
  if (!(stream.gap_hold_s >= 0 && stream.gap_hold_s <= 60))
    throw std::invalid_argument("FeatureStreamConfig: gap_hold_s must be in [0, 60] s");
  return stream;
}

}  // namespace

FeatureStream::FeatureStream(const FeatureConfig& config, const FeatureStreamConfig& stream)
    : config_(config),
      stream_(checked(config, stream)),
      hop_(static_cast<int>(std::lround(config.hop_s * config.analysis_rate))),
      pitch_(config.pitch, config.analysis_rate),
      shape_(config.analysis_rate, config.energy_window_s, config.stationarity_bands, 100.0,
             std::min(7600.0, config.analysis_rate / 2)),
      wavelets_(config.analysis_rate, hop_),
      glottal_(config.glottal, config.analysis_rate, hop_),
      tracker_(config.pitch, config.hop_s, stream.pitch_lag),
      energy_levels_(static_cast<std::size_t>(frames_of(stream.level_window_s, config.hop_s))),
      log_naq_(static_cast<std::size_t>(frames_of(stream.calibration_window_s, config.hop_s))),
      peak_slopes_(static_cast<std::size_t>(frames_of(stream.calibration_window_s, config.hop_s))) {
  const int64_t pitch_right = pitch_.segment_length() - pitch_.segment_length() / 2;
  const int64_t shape_right = shape_.segment_length() - shape_.segment_length() / 2;
  const int64_t wavelet_right = wavelets_.segment_length() - hop_ / 2 - wavelets_.margin();
  right_extent_ = std::max({pitch_right, shape_right, wavelet_right});
  // The longest glottal window: pitch candidates reach down to rate / (max lag + 1.5) (the parabolic refinement of
  // the last lag YIN searches), a little below min_hz.
  max_half_ = glottal_.half_window(config.analysis_rate / (std::ceil(config.analysis_rate / config.pitch.min_hz) + 2));
  // Frames held: the pitch lag, the activity lag, the frames analysed while the glottal window's samples or the
  // last frames' spans arrive, and how far back decisions (seed runs, gap fill, hangover), the energy slope and
  // a motion frame's pooling window read.
  const long K = config.slope_half_frames;
  const long lookback = frames_of(config.gap_fill_s, config.hop_s) + frames_of(config.hangover_s, config.hop_s) +
                        frames_of(config.min_voiced_s, config.hop_s) + 2;
  const long pool = static_cast<long>(std::ceil(1.0 / (config.fps * config.hop_s))) + 2;
  reach_ = std::max(lookback + pool, K + 1);
  const long waits = static_cast<long>((std::max<int64_t>(right_extent_, max_half_) + hop_ - 1) / hop_) + 2;
  ring_ = stream.pitch_lag + stream.activity_lag + K + waits + 16 + 2 * reach_;
  frames_.resize(static_cast<std::size_t>(ring_));
  previous_bands_.assign(static_cast<std::size_t>(config.stationarity_bands), 0.0f);
  bands_.assign(static_cast<std::size_t>(config.stationarity_bands), 0.0f);
  calibration_ = config.calibration;
  calibration_.frames = 0;
}

long FeatureStream::lookahead_samples() const {
  // Row k is final once its last pooled frame j is decided (needs the f0 of j + activity_lag, which needs frame
  // j + activity_lag + pitch_lag analysed), derived (frame j + K analysed) and through the glottal analysis (its
  // window of at most half_window(min f0) samples).
  const long frames_ahead = std::max(stream_.activity_lag + stream_.pitch_lag,
                                     static_cast<long>(config_.slope_half_frames));
  return std::max(frames_ahead * hop_ + static_cast<long>(right_extent_), static_cast<long>(max_half_));
}

const float* FeatureStream::span(int64_t begin, int64_t end) {
  const int64_t held_end = buffer_start_ + static_cast<int64_t>(buffer_.size());
  if (begin >= buffer_start_ && end <= held_end) return buffer_.data() + (begin - buffer_start_);
  scratch_.resize(static_cast<std::size_t>(end - begin));
  for (int64_t i = begin; i < end; ++i) {
    float v = 0;
    if (i >= 0 && i < total_) {
      if (i < buffer_start_) throw std::logic_error("FeatureStream: sample " + std::to_string(i) + " already dropped");
      v = buffer_[static_cast<std::size_t>(i - buffer_start_)];
    }
    scratch_[static_cast<std::size_t>(i - begin)] = v;
  }
  return scratch_.data();
}

void FeatureStream::analyse_frame(long j) {
  Frame& f = at(j);
  f = Frame{};
  const int64_t centre = static_cast<int64_t>(j) * hop_;
  PitchFrame pf;
  const int64_t p0 = centre - pitch_.segment_length() / 2;
  pitch_.analyze(span(p0, p0 + pitch_.segment_length()), pf);
  f.local_peak = pf.local_peak;
  running_peak_ = std::max(running_peak_, static_cast<double>(pf.local_peak));
  const double peak = stream_.levels.peak_abs > 0 ? stream_.levels.peak_abs : running_peak_;
  const int64_t s0 = centre - shape_.segment_length() / 2;
  const double rms = shape_.analyze(span(s0, s0 + shape_.segment_length()), bands_.data());
  f.energy_db = static_cast<float>(std::max(config_.energy_floor_db, 20 * std::log10(std::max(rms, 1e-300))));
  f.stationarity = j == 0 ? 1.0f
                          : static_cast<float>(spectral_stationarity(previous_bands_.data(), bands_.data(),
                                                                     config_.stationarity_bands));
  std::swap(previous_bands_, bands_);
  const int64_t w0 = centre - hop_ / 2 - wavelets_.margin();
  wavelets_.analyze(span(w0, w0 + wavelets_.segment_length()), f.block_max);
  float f0 = 0;
  if (tracker_.push(pf, peak, &f0)) at(tracked_++).f0 = f0;
}

void FeatureStream::derive_frame(long d) {
  // As features.cpp analyse(): band maxima over d - 1 .. d + 1, the energy regression over d +- K, both
  // truncated at the recording's ends.
  const long last = total_frames_ >= 0 ? total_frames_ - 1 : std::numeric_limits<long>::max();
  Frame& f = at(d);
  float m[kPeakSlopeBands];
  for (int b = 0; b < kPeakSlopeBands; ++b) {
    float v = f.block_max[b];
    if (d > 0) v = std::max(v, at(d - 1).block_max[b]);
    if (d + 1 <= last) v = std::max(v, at(d + 1).block_max[b]);
    m[b] = v;
  }
  f.peak_slope = static_cast<float>(peak_slope(m));
  const long K = config_.slope_half_frames;
  const long lo = std::max(0L, d - K), hi = std::min(last, d + K);
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(hi - lo + 1);
  for (long i = lo; i <= hi; ++i) {
    const double x = static_cast<double>(i - d) * config_.hop_s;
    const double e = at(i).energy_db;
    sx += x;
    sy += e;
    sxx += x * x;
    sxy += x * e;
  }
  const double den = n * sxx - sx * sx;
  f.energy_slope = den > 0 ? static_cast<float>((n * sxy - sx * sy) / den) : 0.0f;
}

bool FeatureStream::glottal_frame(long d, bool ending) {
  Frame& f = at(d);
  f.naq = std::numeric_limits<float>::quiet_NaN();
  if (!(f.f0 > 0)) return true;
  const int64_t centre = static_cast<int64_t>(d) * hop_;
  const int half = glottal_.half_window(f.f0);
  if (!ending && centre + half > total_) return false;
  f.naq = static_cast<float>(glottal_.analyze(span(centre - half, centre + half), f.f0));
  return true;
}

double FeatureStream::activity_threshold() const {
  double peak, floor_db;
  if (stream_.levels.energy_given) {
    peak = stream_.levels.energy_peak_db;
    floor_db = stream_.levels.energy_floor_db;
  } else {
    if (energy_levels_.empty()) return std::numeric_limits<double>::infinity();
    peak = energy_levels_.max();
    floor_db = energy_levels_.quantile(0.1);
  }
  return std::min(peak - config_.activity_headroom_db,
                  std::max(peak - config_.activity_range_db, floor_db + config_.activity_snr_db));
}

bool FeatureStream::seed(long j, double threshold) const {
  if (j < 0 || j >= horizon_) return false;  // before the utterance, or beyond what the decision may see
  const Frame& f = at(j);
  return f.f0 > 0 && f.energy_db > threshold;
}

// features.cpp speech_activity() for frame a, on the frames known so far (tracked_): a seed is a voiced frame
// above the threshold in a run of at least min_voiced_s; gaps of up to gap_fill_s between seeds are filled; a
// region extends by up to hangover_s either side while the energy stays above the threshold. Frames not yet
// known count as no seed.
void FeatureStream::decide_frame(long a) {
  // What deciding frame a may see: the frames up to a + activity_lag (all of them once the utterance ended),
  // whatever else has arrived, so that the result never depends on how the samples were cut into pushes. The
  // running levels take each frame's energy as it comes into view.
  horizon_ = total_frames_ >= 0 ? tracked_ : std::min(tracked_, a + stream_.activity_lag + 1);
  for (; levelled_ < horizon_; ++levelled_) energy_levels_.push(at(levelled_).energy_db);
  const double thr = activity_threshold();
  const long min_run = std::max(1L, static_cast<long>(std::round(config_.min_voiced_s / config_.hop_s)));
  const long max_gap = static_cast<long>(std::round(config_.gap_fill_s / config_.hop_s));
  const long hang = static_cast<long>(std::round(config_.hangover_s / config_.hop_s));
  const long hold = std::min(max_gap, static_cast<long>(std::round(stream_.gap_hold_s / config_.hop_s)));
  auto valid = [&](long j) {
    if (!seed(j, thr)) return false;
    long lo = j, hi = j;
    while (hi - lo + 1 < min_run && seed(lo - 1, thr)) --lo;
    while (hi - lo + 1 < min_run && seed(hi + 1, thr)) ++hi;
    return hi - lo + 1 >= min_run;
  };
  auto active = [&](long x) {
    if (x < 0 || x >= horizon_) return false;
    if (valid(x)) return true;
    long p = x - 1;
    while (p >= 0 && x - p <= max_gap && !valid(p)) --p;
    if (p < 0 || x - p > max_gap) return false;
    long n = x + 1;
    for (; n - p - 1 <= max_gap && n < horizon_; ++n)
      if (valid(n)) return true;
    // The gap's end lies beyond the frames in view (never once the utterance ended): held as speech for up to
    // `hold` frames after the last seed (speech usually resumes), or ended.
    return total_frames_ < 0 && n >= horizon_ && n - p - 1 <= max_gap && x - p <= hold;
  };
  uint8_t speaking = active(a) ? 1 : 0;
  if (!speaking && at(a).energy_db > thr) {
    // Forward hangover: the last active frame before a within `hang`, every frame after it up to a above thr.
    for (long j = a - 1; j >= 0 && a - j <= hang; --j) {
      if (active(j)) {
        speaking = 1;
        break;
      }
      if (!(at(j).energy_db > thr)) break;
    }
    // Backward hangover: the first active frame after a within `hang`, every frame from a up to it above thr.
    for (long j = a + 1; !speaking && j < horizon_ && j - a <= hang; ++j) {
      if (active(j)) {
        speaking = 1;
        break;
      }
      if (!(at(j).energy_db > thr)) break;
    }
  }
  at(a).speaking = speaking;
  // The tenseness calibration learns from voiced speech (features.cpp calibrate()).
  if (!config_.use_given_calibration) {
    const Frame& f = at(a);
    if (speaking && f.f0 > 0 && std::isfinite(f.naq) && f.naq > 0) {
      log_naq_.push(std::log(f.naq));
      peak_slopes_.push(f.peak_slope);
    }
  }
}

bool FeatureStream::emit_row(long k, bool ending, std::vector<FeatureRow>& out) {
  const double rate = config_.analysis_rate, fps = config_.fps;
  if (ending) {
    if (k >= motion_frame_count(static_cast<double>(total_) / rate, fps)) return false;
  } else if (!(static_cast<double>(total_) / rate * fps - 1e-9 > static_cast<double>(k))) {
    return false;
  }
  const long J = ending ? total_frames_ : std::numeric_limits<long>::max();
  const double tk = static_cast<double>(k) / fps;
  long j0 = static_cast<long>(std::ceil((tk - 0.5 / fps) / config_.hop_s - 1e-9));
  long j1 = static_cast<long>(std::ceil((tk + 0.5 / fps) / config_.hop_s - 1e-9));
  j0 = std::clamp(j0, 0L, J);
  j1 = std::clamp(j1, 0L, J);
  if (j1 <= j0) {
    j0 = std::clamp(static_cast<long>(std::lround(tk / config_.hop_s)), 0L, std::max(0L, J - 1));
    j1 = j0 + 1;
  }
  if (J == 0) return false;
  if (j1 > decided_ || j1 > naq_done_ || j1 > derived_) return false;
  if (!config_.use_given_calibration) {
    if (static_cast<long>(log_naq_.size()) >= config_.min_calibration_frames) {
      calibration_.log_naq_median = log_naq_.median();
      calibration_.log_naq_scale =
          std::max(config_.min_log_naq_scale, 1.4826 * log_naq_.median_abs_deviation(calibration_.log_naq_median));
      calibration_.peak_slope_median = peak_slopes_.median();
      calibration_.peak_slope_scale = std::max(
          config_.min_peak_slope_scale, 1.4826 * peak_slopes_.median_abs_deviation(calibration_.peak_slope_median));
      calibration_.frames = static_cast<long>(log_naq_.size());
    }
  } else {
    calibration_ = config_.calibration;
  }
  FeatureRow row;
  row.frame = k;
  row.calibration = calibration_;
  // The sums of features.cpp compute_features(), in the same order.
  double n = 0, n_speaking = 0, n_voiced = 0, f0 = 0, energy = 0, slope = 0, ps = 0, st = 0, naq = 0, n_naq = 0;
  for (long j = j0; j < j1; ++j) {
    const Frame& f = at(j);
    n += 1;
    n_speaking += f.speaking;
    energy += f.energy_db;
    slope += f.energy_slope;
    ps += f.peak_slope;
    st += f.stationarity;
    if (f.f0 > 0) {
      n_voiced += 1;
      f0 += f.f0;
      if (std::isfinite(f.naq)) {
        naq += f.naq;
        n_naq += 1;
      }
    }
  }
  row.voiced = n_voiced * 2 >= n;
  row.speaking = n_speaking * 2 >= n;
  row.f0_hz = row.voiced ? f0 / n_voiced : 0.0;
  row.loudness_db = energy / n;
  if (row.speaking) {
    auto& v = row.values;
    v[FeatureTrack::kF0] = row.f0_hz;
    v[FeatureTrack::kEnergy] = energy / n;
    v[FeatureTrack::kEnergySlope] = slope / n;
    v[FeatureTrack::kPeakSlope] = ps / n;
    v[FeatureTrack::kStationarity] = st / n;
    double p[3] = {1.0 / 3, 1.0 / 3, 1.0 / 3};
    if (row.voiced && n_naq > 0) {
      v[FeatureTrack::kNaq] = naq / n_naq;
      tenseness_memberships(v[FeatureTrack::kNaq], v[FeatureTrack::kPeakSlope], calibration_, config_.tenseness_width, p);
    }
    v[FeatureTrack::kTenseLow] = p[0];
    v[FeatureTrack::kTenseMid] = p[1];
    v[FeatureTrack::kTenseHigh] = p[2];
  }
  out.push_back(row);
  return true;
}

void FeatureStream::advance(bool ending, std::vector<FeatureRow>& out) {
  const long J = ending ? total_frames_ : -1;
  auto downstream = [&]() {
    const long K = config_.slope_half_frames;
    while (derived_ < tracked_) {
      const long need = J >= 0 ? std::min(J - 1, derived_ + K) : derived_ + K;
      if (analysed_ <= need) break;
      derive_frame(derived_++);
    }
    while (naq_done_ < tracked_ && glottal_frame(naq_done_, ending)) ++naq_done_;
    // A row leaves as soon as its last frame is decided, so the calibration it uses is that of the frames decided
    // up to it, however the samples arrived.
    while (emit_row(next_row_, ending, out)) ++next_row_;
    while (decided_ < derived_ && decided_ < naq_done_) {
      const bool known = J >= 0 ? tracked_ == J : tracked_ > decided_ + stream_.activity_lag;
      if (!known) break;
      decide_frame(decided_++);
      while (emit_row(next_row_, ending, out)) ++next_row_;
    }
  };
  for (;;) {
    const bool more = J >= 0 ? analysed_ < J
                             : static_cast<int64_t>(analysed_) * hop_ + right_extent_ <= total_;
    if (!more) break;
    // The rings hold what the lags need; a frame older than that is never read again.
    // (decisions and the next row read up to reach_ frames before the oldest cursor)
    const long oldest = std::min({decided_, derived_ - 1, naq_done_});
    if (analysed_ - oldest >= ring_ - reach_) throw std::logic_error("FeatureStream: frame ring too small");
    analyse_frame(analysed_++);
    downstream();
  }
  if (ending && tracked_ < analysed_) {
    finished_f0_.clear();
    tracker_.finish(finished_f0_);
    for (float f0 : finished_f0_) at(tracked_++).f0 = f0;
  }
  downstream();
  // Samples before the earliest one still needed (the next frame's spans, the glottal window of the next glottal
  // frame) are dropped, keeping the buffer to the lags' length.
  const int64_t max_left = std::max<int64_t>({pitch_.segment_length() / 2, shape_.segment_length() / 2,
                                              hop_ / 2 + wavelets_.margin(), max_half_});
  const int64_t keep_from = std::min(static_cast<int64_t>(naq_done_), static_cast<int64_t>(analysed_)) * hop_ - max_left;
  if (keep_from > buffer_start_ + static_cast<int64_t>(hop_) * 64) {
    const auto drop = static_cast<std::ptrdiff_t>(std::min<int64_t>(keep_from - buffer_start_,
                                                                     static_cast<int64_t>(buffer_.size())));
    buffer_.erase(buffer_.begin(), buffer_.begin() + drop);
    buffer_start_ += drop;
  }
}

void FeatureStream::push(const float* samples, std::size_t n, std::vector<FeatureRow>& out, const char* source) {
  check_samples(samples, n, 1, source, total_);
  buffer_.insert(buffer_.end(), samples, samples + n);
  total_ += static_cast<int64_t>(n);
  advance(false, out);
}

void FeatureStream::finish(std::vector<FeatureRow>& out) {
  total_frames_ = static_cast<long>((total_ + hop_ - 1) / hop_);
  advance(true, out);
  reset_utterance();
}

void FeatureStream::reset_utterance() {
  buffer_.clear();
  buffer_start_ = total_ = 0;
  analysed_ = tracked_ = derived_ = naq_done_ = decided_ = next_row_ = horizon_ = levelled_ = 0;
  total_frames_ = -1;
  tracker_.reset();
  std::fill(previous_bands_.begin(), previous_bands_.end(), 0.0f);
}

StreamLevels FeatureStream::levels() const {
  if (stream_.levels.energy_given) {
    StreamLevels l = stream_.levels;
    if (!(l.peak_abs > 0)) l.peak_abs = running_peak_;
    return l;
  }
  StreamLevels l;
  l.peak_abs = stream_.levels.peak_abs > 0 ? stream_.levels.peak_abs : running_peak_;
  if (!energy_levels_.empty()) {
    l.energy_peak_db = energy_levels_.max();
    l.energy_floor_db = energy_levels_.quantile(0.1);
    l.energy_given = true;
  }
  return l;
}

}  // namespace coverbal::audio
