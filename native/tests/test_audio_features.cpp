// SPDX-License-Identifier: GPL-3.0-or-later
// The 9-D feature track on known signals (tones, ramps, silence), frame timing, normalisation,
// cancellation, the streamed second pass, and rate/channel invariance on real speech.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "audio/decode.h"
#include "audio/features.h"
#include "audio/spectral.h"
#include "test_support.h"
#include "portable_random.h"

using namespace coverbal;
using namespace coverbal::audio;

namespace {

// Harmonic tone: 5 harmonics with 1/h amplitudes, peak `amplitude(t)`.
template <class Amp>
std::vector<float> harmonic_tone(double f0, double seconds, double rate, Amp amplitude) {
  std::vector<float> x(static_cast<size_t>(seconds * rate));
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    double v = 0;
    for (int h = 1; h <= 5; ++h) v += std::sin(2 * M_PI * f0 * h * t) / h;
    x[i] = static_cast<float>(amplitude(t) * v / 2.0);
  }
  return x;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

}  // namespace

TEST(AudioFeatures, MotionFrameCount) {
  EXPECT_EQ(motion_frame_count(0, 15), 0);
  EXPECT_EQ(motion_frame_count(1.0, 15), 15);
  EXPECT_EQ(motion_frame_count(1.01, 15), 16);
  EXPECT_EQ(motion_frame_count(121.43333333333334, 60), 7286);  // the ZEGGS take 001 BVH has 7286 frames
  EXPECT_EQ(motion_frame_count(1.0 / 16000, 15), 1);
}

TEST(AudioFeatures, RowCountAndTimingForManyRates) {
  const std::vector<float> x = harmonic_tone(150, 1.37, 16000, [](double) { return 0.5; });
  for (double fps : {10.0, 15.0, 24.0, 30.0, 60.0, 120.0, 240.0}) {
    FeatureConfig c;
    c.fps = fps;
    const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, c);
    EXPECT_EQ(t.values.rows(), static_cast<long>(std::ceil(1.37 * fps - 1e-9))) << fps;
    EXPECT_EQ(static_cast<long>(t.speaking.size()), t.values.rows());
    EXPECT_EQ(t.f0_hz.size(), t.values.rows());
  }
}

TEST(AudioFeatures, SilenceGivesAllZeros) {
  std::vector<float> x(3 * 16000, 0.0f);
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  ASSERT_EQ(t.values.rows(), 45);
  EXPECT_TRUE((t.values.array() == 0).all());
  EXPECT_TRUE((t.normalized.array() == 0).all());
  EXPECT_TRUE((t.f0_hz.array() == 0).all());
  for (size_t k = 0; k < t.speaking.size(); ++k) EXPECT_EQ(t.speaking[k], 0) << k;
}

TEST(AudioFeatures, LowNoiseIsNotSpeech) {
  std::mt19937 rng(11);
  coverbal::testing::normal_distribution<float> noise(0, 1e-3f);
  std::vector<float> x(3 * 16000);
  for (float& v : x) v = noise(rng);
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  long speaking = 0;
  for (uint8_t s : t.speaking) speaking += s;
  EXPECT_LE(speaking, 2) << "white noise taken for speech";
}

class AudioPitchTones : public ::testing::TestWithParam<double> {};

TEST_P(AudioPitchTones, F0OfHarmonicTone) {
  const double f0 = GetParam();
  const std::vector<float> x = harmonic_tone(f0, 1.5, 16000, [](double) { return 0.5; });
  FeatureConfig c;
  c.fps = 100;
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, c);
  std::vector<double> tracked;
  long unvoiced = 0;
  for (long k = 5; k + 5 < t.values.rows(); ++k) {
    if (t.f0_hz(k) > 0) {
      tracked.push_back(t.f0_hz(k));
    } else {
      ++unvoiced;
    }
    EXPECT_NEAR(t.f0_hz(k), f0, 0.01 * f0) << "frame " << k;
  }
  EXPECT_EQ(unvoiced, 0);
  EXPECT_NEAR(median(tracked), f0, 0.002 * f0);
}

INSTANTIATE_TEST_SUITE_P(Tones, AudioPitchTones, ::testing::Values(65.0, 80.0, 120.0, 200.0, 350.0, 480.0));

TEST(AudioFeatures, PitchFollowsAGlide) {
  // f0 100 -> 200 Hz exponentially over 2 s.
  const double rate = 16000;
  std::vector<float> x(static_cast<size_t>(2 * rate));
  double phase = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    const double f = 100 * std::pow(2.0, t / 2);
    phase += 2 * M_PI * f / rate;
    double v = 0;
    for (int h = 1; h <= 5; ++h) v += std::sin(h * phase) / h;
    x[i] = static_cast<float>(0.25 * v);
  }
  FeatureConfig c;
  c.fps = 100;
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, rate, c);
  for (long k = 5; k + 5 < t.values.rows(); ++k)
    EXPECT_NEAR(t.f0_hz(k), 100 * std::pow(2.0, k / 100.0 / 2), 2.0) << "frame " << k;
}

TEST(AudioFeatures, EnergyOfASineIsItsLogRms) {
  const std::vector<float> x = harmonic_tone(200, 1.0, 16000, [](double) { return 1.0; });
  double power = 0;  // RMS of the tone: sum of harmonic powers
  for (int h = 1; h <= 5; ++h) power += 0.5 * std::pow(1.0 / (2.0 * h), 2);
  const double expected = 10 * std::log10(power);
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  // From frame 2 on: the slope regression (+- 50 ms) of frames 0-1 reaches the zero padding before t = 0.
  for (long k = 2; k + 2 < t.values.rows(); ++k) {
    ASSERT_TRUE(t.speaking[static_cast<size_t>(k)]);
    EXPECT_NEAR(t.values(k, FeatureTrack::kEnergy), expected, 0.1) << "frame " << k;
    EXPECT_NEAR(t.values(k, FeatureTrack::kEnergySlope), 0.0, 1.0) << "frame " << k;
    EXPECT_GT(t.values(k, FeatureTrack::kStationarity), 0.99) << "frame " << k;
  }
}

TEST(AudioFeatures, LoudnessIsTheUngatedEnergy) {
  // A tone, then digital silence: loudness equals the energy while speaking and keeps going (at the floor) after,
  // where the paper's features are all zero.
  std::vector<float> x = harmonic_tone(200, 1.0, 16000, [](double) { return 1.0; });
  x.resize(32000, 0.0f);
  FeatureConfig c;
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, c);
  ASSERT_EQ(t.loudness_db.size(), t.values.rows());
  int silent = 0;
  for (long k = 0; k < t.values.rows(); ++k) {
    if (t.speaking[static_cast<size_t>(k)]) {
      EXPECT_DOUBLE_EQ(t.loudness_db(k), t.values(k, FeatureTrack::kEnergy)) << k;
    } else if (k / c.fps > 1.2) {
      ++silent;
      EXPECT_DOUBLE_EQ(t.values(k, FeatureTrack::kEnergy), 0.0) << k;
      EXPECT_NEAR(t.loudness_db(k), c.energy_floor_db, 1e-9) << k;
    }
  }
  EXPECT_GT(silent, 5);
}

TEST(AudioFeatures, EnergySlopeOfAnExponentialRamp) {
  const double db_per_s = 10;  // amplitude exp(a t) with 20 a / ln 10 = 10 dB/s
  const double a = db_per_s * std::log(10.0) / 20;
  const std::vector<float> x = harmonic_tone(160, 2.0, 16000, [&](double t) { return 0.05 * std::exp(a * t); });
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  for (long k = 2; k + 2 < t.values.rows(); ++k) {
    ASSERT_TRUE(t.speaking[static_cast<size_t>(k)]) << k;
    EXPECT_NEAR(t.values(k, FeatureTrack::kEnergySlope), db_per_s, 0.3) << "frame " << k;
  }
}

TEST(AudioSpectral, StationarityOfBandDistributions) {
  const float a[4] = {1, 2, 3, 4}, b[4] = {2, 4, 6, 8}, c[4] = {0, 0, 0, 5}, d[4] = {5, 0, 0, 0}, z[4] = {0, 0, 0, 0};
  EXPECT_NEAR(spectral_stationarity(a, a, 4), 1.0, 1e-12);
  EXPECT_NEAR(spectral_stationarity(a, b, 4), 1.0, 1e-12);  // level does not matter, shape does
  EXPECT_NEAR(spectral_stationarity(c, d, 4), 0.0, 1e-12);
  EXPECT_EQ(spectral_stationarity(z, z, 4), 1.0);
  EXPECT_EQ(spectral_stationarity(z, a, 4), 0.0);
  // Brute force: sum sqrt(p q) of the normalised distributions.
  const double sa = 10, sc = 5;
  EXPECT_NEAR(spectral_stationarity(a, c, 4), std::sqrt(4 / sa * 5 / sc), 1e-7);
}

TEST(AudioSpectral, AlternatingSpectraAreNotStationary) {
  // 400 Hz and 3 kHz tones alternating every 40 ms: consecutive frames straddling a switch differ (25 ms
  // windows 10 ms apart share 15 ms, so the coefficient cannot reach 0; a steady tone gives > 0.99).
  const double rate = 16000;
  std::vector<float> x(static_cast<size_t>(2 * rate));
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    const double f = static_cast<int>(t / 0.04) % 2 ? 3000 : 400;
    x[i] = static_cast<float>(0.3 * std::sin(2 * M_PI * f * t));
  }
  SpectralShapeAnalyzer shape(rate, 0.025, 24, 100, 7600);
  std::vector<float> prev(24), cur(24);
  double min_st = 1, mean_st = 0;
  int n = 0;
  for (int centre = 400; centre + 200 < static_cast<int>(x.size()); centre += 160) {
    shape.analyze(x.data() + centre - 200, cur.data());
    if (centre > 400) {
      const double st = spectral_stationarity(prev.data(), cur.data(), 24);
      min_st = std::min(min_st, st);
      mean_st += st;
      ++n;
    }
    prev = cur;
  }
  EXPECT_LT(min_st, 0.6);
  EXPECT_LT(mean_st / n, 0.9);
}

TEST(AudioFeatures, TensenessIsADistributionAndStatsNormalise) {
  // Alternate breathy-ish and tense-ish tones so the per-utterance calibration has spread.
  const double rate = 16000;
  std::vector<float> x;
  for (int seg = 0; seg < 6; ++seg) {
    const int harmonics = seg % 2 ? 12 : 2;
    for (int i = 0; i < 8000; ++i) {
      const double t = i / rate;
      double v = 0;
      for (int h = 1; h <= harmonics; ++h) v += std::sin(2 * M_PI * 140 * h * t) / h;
      x.push_back(static_cast<float>(0.2 * v));
    }
  }
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, rate, FeatureConfig{});
  for (long k = 0; k < t.values.rows(); ++k) {
    const double sum = t.values(k, FeatureTrack::kTenseLow) + t.values(k, FeatureTrack::kTenseMid) +
                       t.values(k, FeatureTrack::kTenseHigh);
    EXPECT_NEAR(sum, t.speaking[static_cast<size_t>(k)] ? 1.0 : 0.0, 1e-9) << k;
  }
  for (int d = 0; d < FeatureTrack::kDims; ++d) {
    double s = 0, s2 = 0, n = 0;
    for (long k = 0; k < t.values.rows(); ++k) {
      if (!t.speaking[static_cast<size_t>(k)]) continue;
      if ((d == FeatureTrack::kF0 || d == FeatureTrack::kNaq) && t.values(k, d) == 0) continue;
      s += t.normalized(k, d);
      s2 += t.normalized(k, d) * t.normalized(k, d);
      n += 1;
    }
    ASSERT_EQ(n, t.stats.count(d)) << FeatureTrack::names[static_cast<size_t>(d)];
    EXPECT_NEAR(s / n, 0.0, 1e-9) << FeatureTrack::names[static_cast<size_t>(d)];
    if (t.stats.stddev(d) > 1e-6) {
      EXPECT_NEAR(s2 / n, 1.0, 1e-6) << FeatureTrack::names[static_cast<size_t>(d)];
    }
  }
}

TEST(AudioFeatures, CancelThrows) {
  const std::vector<float> x = harmonic_tone(150, 12.0, 16000, [](double) { return 0.5; });
  int calls = 0;
  Progress stop([&](double, const std::string&) { return ++calls < 3; });
  EXPECT_THROW(compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{}, stop), Cancelled);
}

TEST(AudioFeatures, SecondPassWithoutCacheIsIdentical) {
  COVERBAL_REQUIRE_SHARED(path, "speech/jfk.flac");
  FeatureConfig cached, streamed;
  streamed.cache_seconds = 1;  // forces the second pass to decode and resample again
  const FeatureTrack a = compute_features_file(path, cached);
  const FeatureTrack b = compute_features_file(path, streamed);
  ASSERT_EQ(a.values.rows(), b.values.rows());
  EXPECT_EQ((a.values - b.values).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.speaking, b.speaking);
}

TEST(AudioFeatures, RealSpeechIsPlausible) {
  COVERBAL_REQUIRE_SHARED(path, "zeggs/001_Neutral_0.wav");
  const FeatureTrack t = compute_features_file(path, FeatureConfig{});
  EXPECT_EQ(t.values.rows(), 1822);  // ceil(121.433 s * 15)
  double speaking = 0;
  std::vector<double> f0, naq;
  for (long k = 0; k < t.values.rows(); ++k) {
    speaking += t.speaking[static_cast<size_t>(k)];
    if (t.values(k, FeatureTrack::kF0) > 0) f0.push_back(t.values(k, FeatureTrack::kF0));
    if (t.values(k, FeatureTrack::kNaq) > 0) naq.push_back(t.values(k, FeatureTrack::kNaq));
  }
  speaking /= static_cast<double>(t.values.rows());
  EXPECT_GT(speaking, 0.4);
  EXPECT_LT(speaking, 0.95);
  EXPECT_GT(median(f0), 150);  // one female speaker
  EXPECT_LT(median(f0), 300);
  EXPECT_GT(median(naq), 0.05);  // modal speech: NAQ ~ 0.08-0.2 in the literature
  EXPECT_LT(median(naq), 0.25);
  EXPECT_GT(t.calibration.frames, 1000);
}

// The same recording at other rates and as stereo gives (nearly) the same features.
TEST(AudioFeatures, RateAndChannelInvariance) {
  COVERBAL_REQUIRE_SHARED(path, "zeggs/001_Neutral_0.wav");
  auto source = open_file_source(path, 16000);
  std::vector<float> ref = read_all(*source);
  ref.resize(30 * 16000);
  FeatureConfig c;
  c.fps = 100;
  const FeatureTrack base = compute_features_samples(ref.data(), ref.size(), 1, 16000, c);
  struct Version {
    const char* name;
    double rate;
    int channels;
    double voicing_agree, f0_rel, energy_db, naq_rel, peak_slope, stationarity;
  };
  const Version versions[] = {
      // name, rate, channels, min voicing agreement, max median |f0 rel diff|, |energy diff| dB, |NAQ rel diff|,
      // |peak slope diff|, |stationarity diff| (medians over speaking frames)
      {"stereo 16 kHz", 16000, 2, 0.999, 1e-6, 1e-4, 1e-4, 1e-4, 1e-5},
      {"44.1 kHz", 44100, 1, 0.995, 1e-4, 0.01, 0.06, 0.01, 1e-4},
      {"48 kHz", 48000, 1, 0.995, 1e-4, 0.01, 0.06, 0.01, 1e-4},
      // Band-limited to 4 kHz: f0, voicing, energy and stationarity hold; NAQ and peak slope (bands up to
      // 8 kHz) shift.
      {"8 kHz", 8000, 1, 0.99, 1e-3, 0.05, 0.2, 0.1, 1e-3},
  };
  for (const Version& v : versions) {
    std::vector<float> x;
    if (v.channels == 2) {
      for (float s : ref) {
        x.push_back(s);
        x.push_back(s);
      }
    } else {
      auto conv = memory_source(ref.data(), ref.size(), 1, 16000, v.rate);
      x = read_all(*conv);
    }
    const FeatureTrack t = compute_features_samples(x.data(), x.size() / static_cast<size_t>(v.channels), v.channels, v.rate, c);
    ASSERT_NEAR(static_cast<double>(t.values.rows()), static_cast<double>(base.values.rows()), 1) << v.name;
    const long T = std::min(t.values.rows(), base.values.rows());
    double agree = 0;
    std::vector<double> f0_rel, energy, naq_rel, ps, st;
    for (long k = 0; k < T; ++k) {
      agree += (t.f0_hz(k) > 0) == (base.f0_hz(k) > 0);
      const bool sp = t.speaking[static_cast<size_t>(k)] && base.speaking[static_cast<size_t>(k)];
      if (t.f0_hz(k) > 0 && base.f0_hz(k) > 0) {
        f0_rel.push_back(std::abs(t.f0_hz(k) / base.f0_hz(k) - 1));
      }
      if (!sp) continue;
      energy.push_back(std::abs(t.values(k, FeatureTrack::kEnergy) - base.values(k, FeatureTrack::kEnergy)));
      ps.push_back(std::abs(t.values(k, FeatureTrack::kPeakSlope) - base.values(k, FeatureTrack::kPeakSlope)));
      st.push_back(std::abs(t.values(k, FeatureTrack::kStationarity) - base.values(k, FeatureTrack::kStationarity)));
      if (t.values(k, FeatureTrack::kNaq) > 0 && base.values(k, FeatureTrack::kNaq) > 0)
        naq_rel.push_back(std::abs(t.values(k, FeatureTrack::kNaq) / base.values(k, FeatureTrack::kNaq) - 1));
    }
    agree /= static_cast<double>(T);
    std::cout << v.name << ": voicing agreement " << agree << ", median |f0 rel diff| " << median(f0_rel)
              << ", median |energy diff| dB " << median(energy) << ", median |NAQ rel diff| " << median(naq_rel)
              << ", median |peak slope diff| " << median(ps) << ", median |stationarity diff| " << median(st) << "\n";
    EXPECT_GE(agree, v.voicing_agree) << v.name;
    EXPECT_LE(median(f0_rel), v.f0_rel) << v.name;
    EXPECT_LE(median(energy), v.energy_db) << v.name;
    EXPECT_LE(median(naq_rel), v.naq_rel) << v.name;
    EXPECT_LE(median(ps), v.peak_slope) << v.name;
    EXPECT_LE(median(st), v.stationarity) << v.name;
  }
}
