// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/features.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "audio/dsp.h"
#include "audio/spectral.h"
#include "common/error.h"

namespace coverbal::audio {

const std::array<const char*, FeatureTrack::kDims> FeatureTrack::names = {
    "f0_hz", "energy_db", "energy_slope_db_per_s", "naq", "peak_slope",
    "spectral_stationarity", "tense_low", "tense_mid", "tense_high"};

long motion_frame_count(double duration_s, double fps) {
  if (!(duration_s > 0)) return 0;
  return static_cast<long>(std::ceil(duration_s * fps - 1e-9));
}

void check_feature_config(const FeatureConfig& c) {
  if (!(c.fps > 0 && c.fps <= 1000)) throw std::invalid_argument("FeatureConfig: fps must be in (0, 1000]");
  if (!(c.analysis_rate >= 16000 && c.analysis_rate <= 96000))
    throw std::invalid_argument("FeatureConfig: analysis_rate must be in [16000, 96000] Hz");
  if (!(c.hop_s >= 0.002 && c.hop_s <= 0.05)) throw std::invalid_argument("FeatureConfig: hop_s must be in [2, 50] ms");
  if (c.slope_half_frames < 1) throw std::invalid_argument("FeatureConfig: slope_half_frames must be >= 1");
  if (c.stationarity_bands < 2) throw std::invalid_argument("FeatureConfig: stationarity_bands must be >= 2");
  if (!(c.tenseness_width > 0)) throw std::invalid_argument("FeatureConfig: tenseness_width must be > 0");
  if (c.use_given_calibration && !(c.calibration.log_naq_scale > 0 && c.calibration.peak_slope_scale > 0))
    throw std::invalid_argument("FeatureConfig: calibration scales must be > 0");
}

void tenseness_memberships(double naq, double ps, const TensenessCalibration& cal, double width, double* out3) {
  const double s = 0.5 * ((ps - cal.peak_slope_median) / cal.peak_slope_scale -
                          (std::log(naq) - cal.log_naq_median) / cal.log_naq_scale);
  double m[3], sum = 0;
  for (int i = 0; i < 3; ++i) {
    const double d = s - (i - 1);
    m[i] = std::exp(-d * d / (2 * width * width));
    sum += m[i];
  }
  for (int i = 0; i < 3; ++i) out3[i] = sum > 0 ? m[i] / sum : (i == 0 && s < 0) || (i == 2 && s > 0) ? 1.0 : 0.0;
}

namespace {

// Per analysis frame (j = 0..J-1, centre j * hop).
struct AnalysisTracks {
  std::vector<PitchFrame> pitch;
  std::vector<float> energy_db;
  std::vector<float> block_max;   // [J][kPeakSlopeBands]
  std::vector<float> f0;          // Viterbi output, 0 unvoiced
  std::vector<float> naq;         // NaN where unvoiced / no cycle
  std::vector<float> peak_slope, stationarity, energy_slope;
  std::vector<uint8_t> speaking;
  double global_peak = 0;
  long cycles = 0;
};

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

void speech_activity(const FeatureConfig& c, AnalysisTracks& a) {
  const size_t J = a.energy_db.size();
  a.speaking.assign(J, 0);
  if (J == 0) return;
  std::vector<double> e(a.energy_db.begin(), a.energy_db.end());
  const double peak = *std::max_element(e.begin(), e.end());
  std::vector<double> sorted = e;
  const size_t p10 = J / 10;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(p10), sorted.end());
  const double floor_db = sorted[p10];
  const double threshold =
      std::min(peak - c.activity_headroom_db, std::max(peak - c.activity_range_db, floor_db + c.activity_snr_db));
  std::vector<uint8_t> seed(J, 0);
  for (size_t j = 0; j < J; ++j) seed[j] = a.f0[j] > 0 && e[j] > threshold;
  // Drop voiced runs shorter than min_voiced_s.
  const size_t min_run = static_cast<size_t>(std::max(1.0, std::round(c.min_voiced_s / c.hop_s)));
  for (size_t j = 0; j < J;) {
    if (!seed[j]) {
      ++j;
      continue;
    }
    size_t end = j;
    while (end < J && seed[end]) ++end;
    if (end - j < min_run) std::fill(seed.begin() + static_cast<std::ptrdiff_t>(j), seed.begin() + static_cast<std::ptrdiff_t>(end), 0);
    j = end;
  }
  // Fill short gaps between seeds.
  const size_t max_gap = static_cast<size_t>(std::round(c.gap_fill_s / c.hop_s));
  std::vector<uint8_t> active = seed;
  long last_on = -1;
  for (size_t j = 0; j < J; ++j) {
    if (!seed[j]) continue;
    if (last_on >= 0 && j - static_cast<size_t>(last_on) - 1 <= max_gap)
      std::fill(active.begin() + last_on + 1, active.begin() + static_cast<std::ptrdiff_t>(j), 1);
    last_on = static_cast<long>(j);
  }
  // Hangover at region edges while the energy stays above the threshold.
  const size_t hang = static_cast<size_t>(std::round(c.hangover_s / c.hop_s));
  a.speaking = active;
  for (size_t j = 0; j < J; ++j) {
    if (!active[j]) continue;
    if (j + 1 < J && !active[j + 1])
      for (size_t k = j + 1; k < J && k <= j + hang && !active[k] && e[k] > threshold; ++k) a.speaking[k] = 1;
    if (j > 0 && !active[j - 1])
      for (size_t k = j; k-- > 0 && k + hang >= j && !active[k] && e[k] > threshold;) a.speaking[k] = 1;
  }
}

TensenessCalibration calibrate(const FeatureConfig& c, const AnalysisTracks& a) {
  std::vector<double> log_naq, ps;
  for (size_t j = 0; j < a.f0.size(); ++j) {
    if (!a.speaking[j] || !(a.f0[j] > 0) || !std::isfinite(a.naq[j]) || !(a.naq[j] > 0)) continue;
    log_naq.push_back(std::log(a.naq[j]));
    ps.push_back(a.peak_slope[j]);
  }
  TensenessCalibration cal = c.calibration;
  cal.frames = 0;
  if (static_cast<long>(log_naq.size()) < c.min_calibration_frames) return cal;
  auto robust = [](const std::vector<double>& v, double floor, double& centre, double& scale) {
    centre = median_of(v);
    std::vector<double> dev(v.size());
    for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - centre);
    scale = std::max(floor, 1.4826 * median_of(dev));
  };
  robust(log_naq, c.min_log_naq_scale, cal.log_naq_median, cal.log_naq_scale);
  robust(ps, c.min_peak_slope_scale, cal.peak_slope_median, cal.peak_slope_scale);
  cal.frames = static_cast<long>(log_naq.size());
  return cal;
}

bool column_defined(const FeatureTrack& t, long k, int col) {
  if (!t.speaking[static_cast<size_t>(k)]) return false;
  if (col == FeatureTrack::kF0 || col == FeatureTrack::kNaq) return t.values(k, col) != 0;
  return true;
}

// Pass 1: pitch candidates, energy, mel bands, wavelet maxima. Pass 2: NAQ on voiced frames.
AnalysisTracks analyse(SampleSource& source, const FeatureConfig& c, const Progress& progress) {
  const double rate = source.output_rate();
  const int hop = static_cast<int>(std::lround(c.hop_s * rate));
  const double expected = std::max(1.0, source.info().duration_s() * rate / hop);
  AnalysisTracks a;
  PitchAnalyzer pitch(c.pitch, rate);
  SpectralShapeAnalyzer shape(rate, c.energy_window_s, c.stationarity_bands, 100.0, std::min(7600.0, rate / 2));
  PeakSlopeAnalyzer wavelets(rate, hop);
  const int B = c.stationarity_bands;
  const int lookback = 8192;
  {
    SlidingSignal signal(source, lookback);
    PitchFrame pf;
    float bands[256], previous_bands[256], bmax[kPeakSlopeBands];
    if (B > 256) throw std::invalid_argument("FeatureConfig: at most 256 stationarity bands");
    for (long j = 0;; ++j) {
      const int64_t centre = static_cast<int64_t>(j) * hop;
      signal.ensure(centre);
      if (signal.ended() && centre >= signal.available()) break;
      const int64_t p0 = centre - pitch.segment_length() / 2;
      pitch.analyze(signal.span(p0, p0 + pitch.segment_length()), pf);
      a.pitch.push_back(pf);
      a.global_peak = std::max(a.global_peak, static_cast<double>(pf.local_peak));
      const int64_t s0 = centre - shape.segment_length() / 2;
      const double rms = shape.analyze(signal.span(s0, s0 + shape.segment_length()), bands);
      a.energy_db.push_back(static_cast<float>(std::max(c.energy_floor_db, 20 * std::log10(std::max(rms, 1e-300)))));
      // Stationarity needs only the previous frame's bands: computed here so no [J][B] array is kept.
      a.stationarity.push_back(j == 0 ? 1.0f : static_cast<float>(spectral_stationarity(previous_bands, bands, B)));
      std::copy(bands, bands + B, previous_bands);
      const int64_t w0 = centre - hop / 2 - wavelets.margin();
      wavelets.analyze(signal.span(w0, w0 + wavelets.segment_length()), bmax);
      a.block_max.insert(a.block_max.end(), bmax, bmax + kPeakSlopeBands);
      if (j % 500 == 0) progress.update(0.7 * std::min(1.0, j / expected), "speech features: pitch and spectra");
    }
  }
  const size_t J = a.pitch.size();
  a.f0 = track_pitch(a.pitch, a.global_peak, c.pitch, c.hop_s);
  // Per-frame derived measures.
  a.peak_slope.resize(J);
  a.energy_slope.resize(J);
  for (size_t j = 0; j < J; ++j) {
    float m[kPeakSlopeBands];
    for (int b = 0; b < kPeakSlopeBands; ++b) {
      float v = a.block_max[j * kPeakSlopeBands + static_cast<size_t>(b)];
      if (j > 0) v = std::max(v, a.block_max[(j - 1) * kPeakSlopeBands + static_cast<size_t>(b)]);
      if (j + 1 < J) v = std::max(v, a.block_max[(j + 1) * kPeakSlopeBands + static_cast<size_t>(b)]);
      m[b] = v;
    }
    a.peak_slope[j] = static_cast<float>(peak_slope(m));
    // Least-squares slope of energy over j +- K (truncated at the ends), in dB per second.
    const long K = c.slope_half_frames;
    const long lo = std::max(0L, static_cast<long>(j) - K), hi = std::min(static_cast<long>(J) - 1, static_cast<long>(j) + K);
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = static_cast<double>(hi - lo + 1);
    for (long i = lo; i <= hi; ++i) {
      const double x = (i - static_cast<long>(j)) * c.hop_s;
      sx += x;
      sy += a.energy_db[static_cast<size_t>(i)];
      sxx += x * x;
      sxy += x * a.energy_db[static_cast<size_t>(i)];
    }
    const double den = n * sxx - sx * sx;
    a.energy_slope[j] = den > 0 ? static_cast<float>((n * sxy - sx * sy) / den) : 0.0f;
  }
  std::vector<float>().swap(a.block_max);
  speech_activity(c, a);
  // Pass 2: glottal analysis where voiced.
  a.naq.assign(J, std::numeric_limits<float>::quiet_NaN());
  source.rewind();
  {
    GlottalAnalyzer glottal(c.glottal, rate, hop);
    SlidingSignal signal(source, lookback);
    for (size_t j = 0; j < J; ++j) {
      if (j % 500 == 0) progress.update(0.7 + 0.3 * static_cast<double>(j) / static_cast<double>(J), "speech features: glottal source");
      if (!(a.f0[j] > 0)) continue;
      const int64_t centre = static_cast<int64_t>(j) * hop;
      const int half = glottal.half_window(a.f0[j]);
      int cycles = 0;
      const double naq = glottal.analyze(signal.span(centre - half, centre + half), a.f0[j], &cycles);
      a.naq[j] = static_cast<float>(naq);
      a.cycles += cycles;
    }
  }
  return a;
}

}  // namespace

FeatureTrack compute_features(SampleSource& source, const FeatureConfig& c, const Progress& progress) {
  check_feature_config(c);
  if (std::abs(source.output_rate() - c.analysis_rate) > 1e-9)
    throw std::invalid_argument("compute_features: source rate differs from FeatureConfig::analysis_rate");
  progress.update(0.0, "speech features");
  // The second (glottal) pass replays the decoded signal from memory for recordings up to
  // cache_seconds; longer ones are decoded again, so memory stays bounded.
  CachedSource cached(source, static_cast<size_t>(c.cache_seconds * c.analysis_rate));
  AnalysisTracks a = analyse(cached, c, progress);
  FeatureTrack t;
  t.fps = c.fps;
  t.source = source.info();
  t.duration_s = t.source.duration_s();
  t.analysis_frames = static_cast<long>(a.f0.size());
  t.voiced_cycles = a.cycles;
  t.calibration = c.use_given_calibration ? c.calibration : calibrate(c, a);
  const long T = motion_frame_count(t.duration_s, c.fps);
  const long J = static_cast<long>(a.f0.size());
  t.values = Eigen::MatrixXd::Zero(T, FeatureTrack::kDims);
  t.speaking.assign(static_cast<size_t>(T), 0);
  t.voiced.assign(static_cast<size_t>(T), 0);
  t.f0_hz = Eigen::VectorXd::Zero(T);
  t.loudness_db = Eigen::VectorXd::Constant(T, c.energy_floor_db);
  for (long k = 0; k < T && J > 0; ++k) {
    const double tk = k / c.fps;
    long j0 = static_cast<long>(std::ceil((tk - 0.5 / c.fps) / c.hop_s - 1e-9));
    long j1 = static_cast<long>(std::ceil((tk + 0.5 / c.fps) / c.hop_s - 1e-9));  // exclusive
    j0 = std::clamp(j0, 0L, J);
    j1 = std::clamp(j1, 0L, J);
    if (j1 <= j0) {  // fps above the analysis rate, or past the last frame: the nearest frame
      j0 = std::clamp(static_cast<long>(std::lround(tk / c.hop_s)), 0L, J - 1);
      j1 = j0 + 1;
    }
    double n = 0, n_speaking = 0, n_voiced = 0, f0 = 0, energy = 0, slope = 0, ps = 0, st = 0, naq = 0, n_naq = 0;
    for (long j = j0; j < j1; ++j) {
      const size_t u = static_cast<size_t>(j);
      n += 1;
      n_speaking += a.speaking[u];
      energy += a.energy_db[u];
      slope += a.energy_slope[u];
      ps += a.peak_slope[u];
      st += a.stationarity[u];
      if (a.f0[u] > 0) {
        n_voiced += 1;
        f0 += a.f0[u];
        if (std::isfinite(a.naq[u])) {
          naq += a.naq[u];
          n_naq += 1;
        }
      }
    }
    const bool voiced = n_voiced * 2 >= n;
    const bool speaking = n_speaking * 2 >= n;
    t.voiced[static_cast<size_t>(k)] = voiced;
    t.speaking[static_cast<size_t>(k)] = speaking;
    t.f0_hz(k) = voiced ? f0 / n_voiced : 0.0;
    t.loudness_db(k) = energy / n;
    if (!speaking) continue;  // all features 0 outside speech, as in the paper
    auto row = t.values.row(k);
    row(FeatureTrack::kF0) = t.f0_hz(k);
    row(FeatureTrack::kEnergy) = energy / n;
    row(FeatureTrack::kEnergySlope) = slope / n;
    row(FeatureTrack::kPeakSlope) = ps / n;
    row(FeatureTrack::kStationarity) = st / n;
    double p[3] = {1.0 / 3, 1.0 / 3, 1.0 / 3};  // no glottal cycle: tenseness undetermined
    if (voiced && n_naq > 0) {
      row(FeatureTrack::kNaq) = naq / n_naq;
      tenseness_memberships(row(FeatureTrack::kNaq), row(FeatureTrack::kPeakSlope), t.calibration, c.tenseness_width, p);
    }
    row(FeatureTrack::kTenseLow) = p[0];
    row(FeatureTrack::kTenseMid) = p[1];
    row(FeatureTrack::kTenseHigh) = p[2];
  }
  t.stats = compute_stats({&t});
  t.normalized = normalize(t, t.stats);
  progress.update(1.0, "speech features");
  return t;
}

FeatureTrack compute_features_file(const std::string& path, const FeatureConfig& config, const Progress& progress) {
  check_feature_config(config);
  auto source = open_file_source(path, config.analysis_rate);
  if (source->info().source_frames <= 0) throw InputError(path, "audio holds no samples");
  return compute_features(*source, config, progress);
}

FeatureTrack compute_features_samples(const float* samples, size_t n, int channels, double rate,
                                      const FeatureConfig& config, const Progress& progress, const std::string& source) {
  check_feature_config(config);
  if (n == 0) throw InputError(source, "audio holds no samples");
  if (channels >= 1) check_samples(samples, n, channels, source);
  auto mem = memory_source(samples, n, channels, rate, config.analysis_rate);
  return compute_features(*mem, config, progress);
}

FeatureStats compute_stats(const std::vector<const FeatureTrack*>& tracks) {
  const int D = FeatureTrack::kDims;
  FeatureStats s;
  s.mean = Eigen::VectorXd::Zero(D);
  s.stddev = Eigen::VectorXd::Ones(D);
  s.count = Eigen::VectorXd::Zero(D);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(D), sum2 = Eigen::VectorXd::Zero(D);
  for (const FeatureTrack* t : tracks)
    for (long k = 0; k < t->values.rows(); ++k)
      for (int d = 0; d < D; ++d) {
        if (!column_defined(*t, k, d)) continue;
        const double v = t->values(k, d);
        sum(d) += v;
        sum2(d) += v * v;
        s.count(d) += 1;
      }
  for (int d = 0; d < D; ++d) {
    if (s.count(d) == 0) continue;
    s.mean(d) = sum(d) / s.count(d);
    const double var = std::max(0.0, sum2(d) / s.count(d) - s.mean(d) * s.mean(d));
    s.stddev(d) = std::max(1e-9, std::sqrt(var));
  }
  return s;
}

Eigen::MatrixXd normalize(const FeatureTrack& t, const FeatureStats& s) {
  if (s.mean.size() != FeatureTrack::kDims || s.stddev.size() != FeatureTrack::kDims)
    throw std::invalid_argument("normalize: stats must have 9 entries");
  Eigen::MatrixXd z = Eigen::MatrixXd::Zero(t.values.rows(), FeatureTrack::kDims);
  for (long k = 0; k < t.values.rows(); ++k)
    for (int d = 0; d < FeatureTrack::kDims; ++d)
      if (column_defined(t, k, d)) z(k, d) = (t.values(k, d) - s.mean(d)) / s.stddev(d);
  return z;
}

std::string features_csv(const FeatureTrack& t) {
  std::ostringstream out;
  out.precision(7);
  out << "time_s";
  for (const char* n : FeatureTrack::names) out << ',' << n;
  out << ",speaking,voiced,tracker_f0_hz\n";
  for (long k = 0; k < t.values.rows(); ++k) {
    out << k / t.fps;
    for (int d = 0; d < FeatureTrack::kDims; ++d) out << ',' << t.values(k, d);
    out << ',' << int(t.speaking[static_cast<size_t>(k)]) << ',' << int(t.voiced[static_cast<size_t>(k)]) << ','
        << t.f0_hz(k) << '\n';
  }
  out << "# fps=" << t.fps << " duration_s=" << t.duration_s << " source_rate=" << t.source.source_rate
      << " channels=" << t.source.channels << " format=" << t.source.format << '\n';
  out << "# stats (speaking frames; f0 and naq also voiced): name mean stddev count\n";
  for (int d = 0; d < FeatureTrack::kDims; ++d)
    out << "# " << FeatureTrack::names[static_cast<size_t>(d)] << ' ' << t.stats.mean(d) << ' ' << t.stats.stddev(d)
        << ' ' << t.stats.count(d) << '\n';
  out << "# tenseness calibration: log_naq_median=" << t.calibration.log_naq_median
      << " log_naq_scale=" << t.calibration.log_naq_scale << " peak_slope_median=" << t.calibration.peak_slope_median
      << " peak_slope_scale=" << t.calibration.peak_slope_scale << " frames=" << t.calibration.frames << '\n';
  return out.str();
}

}  // namespace coverbal::audio
