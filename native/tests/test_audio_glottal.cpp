// SPDX-License-Identifier: GPL-3.0-or-later
// IAIF / GCI / NAQ and peak slope on synthetic LF-model vowels whose true NAQ is known; LPC against the
// normal equations.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <iostream>
#include <random>
#include <string>

#include "audio/features.h"
#include "audio/glottal.h"
#include "audio/spectral.h"
#include "test_audio_signals.h"
#include "portable_random.h"

using namespace coverbal::audio;
using coverbal::testing::lf_vowel;

TEST(AudioLpc, MatchesNormalEquations) {
  std::mt19937 rng(7);
  coverbal::testing::normal_distribution<double> noise(0, 1);
  std::vector<double> x(2000);
  double y1 = 0, y2 = 0;
  for (double& v : x) {  // AR(2) with poles at 0.9 e^{+-j0.5}
    v = noise(rng) + 2 * 0.9 * std::cos(0.5) * y1 - 0.81 * y2;
    y2 = y1;
    y1 = v;
  }
  const int p = 6;
  double a[8];
  lpc(x.data(), x.size(), p, a);
  Eigen::MatrixXd R(p, p);
  Eigen::VectorXd r(p + 1);
  for (int k = 0; k <= p; ++k) {
    double s = 0;
    for (size_t t = static_cast<size_t>(k); t < x.size(); ++t) s += x[t] * x[t - static_cast<size_t>(k)];
    r(k) = s;
  }
  r(0) *= 1 + 1e-9;  // the same white-noise correction lpc() applies
  for (int i = 0; i < p; ++i)
    for (int j = 0; j < p; ++j) R(i, j) = r(std::abs(i - j));
  const Eigen::VectorXd sol = R.ldlt().solve(-r.segment(1, p));
  for (int k = 1; k <= p; ++k) EXPECT_NEAR(a[k], sol(k - 1), 1e-8) << "coefficient " << k;
  EXPECT_NEAR(a[1], -2 * 0.9 * std::cos(0.5), 0.05);
  EXPECT_NEAR(a[2], 0.81, 0.05);
}

TEST(AudioLpc, SilenceGivesIdentityFilter) {
  std::vector<double> x(400, 0.0);
  double a[21];
  EXPECT_EQ(lpc(x.data(), x.size(), 20, a), 0.0);
  EXPECT_EQ(a[0], 1.0);
  for (int k = 1; k <= 20; ++k) EXPECT_EQ(a[k], 0.0);
}

TEST(AudioGlottal, GcisOfAPulseTrain) {
  std::vector<double> dg(1000, 0.0);
  for (int i = 37; i < 1000; i += 133) dg[static_cast<size_t>(i)] = -1.0;
  std::vector<int> gcis;
  find_gcis(dg.data(), 1000, 133.0, 0.25, gcis);
  ASSERT_EQ(gcis.size(), 8u);
  for (size_t k = 0; k < gcis.size(); ++k) EXPECT_EQ(gcis[k], 37 + 133 * static_cast<int>(k));
}

struct NaqCase {
  double rd, f0;
  char vowel;
  double tolerance = 0.10;
};

// Readable, deterministic test names (the default prints the struct's bytes, padding included).
void PrintTo(const NaqCase& c, std::ostream* os) { *os << c.vowel << " Rd " << c.rd << " f0 " << c.f0; }
std::string naq_case_name(const ::testing::TestParamInfo<NaqCase>& info) {
  const NaqCase& c = info.param;
  return std::string(1, c.vowel) + "_rd" + std::to_string(static_cast<int>(std::lround(c.rd * 10))) + "_f0_" +
         std::to_string(static_cast<int>(c.f0));
}

class AudioNaq : public ::testing::TestWithParam<NaqCase> {};

// NAQ from IAIF on an LF vowel within 10 % of the NAQ of the LF flow that produced it.
TEST_P(AudioNaq, WithinTenPercentOfTruth) {
  const NaqCase c = GetParam();
  const double rate = 16000;
  double true_naq = 0;
  const std::vector<float> s = lf_vowel(c.rd, c.f0, 1.0, rate, &true_naq, c.vowel);
  GlottalConfig config;
  const int hop = 160;
  GlottalAnalyzer glottal(config, rate, hop);
  double sum = 0;
  int frames = 0;
  for (int centre = 3200; centre < 12800; centre += hop) {
    const int half = glottal.half_window(c.f0);
    int cycles = 0;
    const double naq = glottal.analyze(s.data() + centre - half, c.f0, &cycles);
    if (std::isfinite(naq)) {
      sum += naq;
      ++frames;
    }
  }
  ASSERT_GT(frames, 50);
  const double estimate = sum / frames;
  EXPECT_NEAR(estimate / true_naq, 1.0, c.tolerance) << "Rd " << c.rd << " f0 " << c.f0 << ": true NAQ " << true_naq
                                              << ", estimated " << estimate;
}

// The cases the defaults were tuned on (vowel /a/, f0 110 / 140 / 210 Hz, Rd 0.5 / 1 / 2) ...
INSTANTIATE_TEST_SUITE_P(TunedOn, AudioNaq,
                         ::testing::Values(NaqCase{0.5, 110, 'a'}, NaqCase{1.0, 110, 'a'}, NaqCase{2.0, 110, 'a'},
                                           NaqCase{0.5, 140, 'a'}, NaqCase{1.0, 140, 'a'}, NaqCase{2.0, 140, 'a'},
                                           NaqCase{0.5, 210, 'a'}, NaqCase{1.0, 210, 'a'}, NaqCase{2.0, 210, 'a'}),
                         naq_case_name);
// ... and held-out f0 / Rd values.
INSTANTIATE_TEST_SUITE_P(HeldOut, AudioNaq,
                         ::testing::Values(NaqCase{0.6, 95, 'a'}, NaqCase{0.8, 95, 'a'}, NaqCase{1.5, 95, 'a'},
                                           NaqCase{2.2, 95, 'a'}, NaqCase{0.6, 125, 'a'}, NaqCase{1.5, 125, 'a'},
                                           NaqCase{2.2, 125, 'a'}, NaqCase{0.8, 180, 'a'}, NaqCase{1.5, 180, 'a'},
                                           NaqCase{0.6, 240, 'a'}, NaqCase{1.5, 240, 'a'}),
                         naq_case_name);
// Low-F1 /i/ is IAIF's hard case (F1 near the first harmonics): 15 % at a low f0; above ~150 Hz it fails
// outright (docs/features.md).
INSTANTIATE_TEST_SUITE_P(LowF1, AudioNaq,
                         ::testing::Values(NaqCase{0.8, 120, 'i', 0.15}, NaqCase{1.5, 120, 'i', 0.15}),
                         naq_case_name);

TEST(AudioNaq, FullPipelineOrdersVoiceQualities) {
  // Through compute_features: NAQ near the truth and peak slope tense > modal > breathy.
  const double rate = 16000;
  double naq[3], ps[3];
  const double rds[3] = {2.5, 1.0, 0.4};  // breathy, modal, tense
  for (int i = 0; i < 3; ++i) {
    double truth = 0;
    const std::vector<float> s = lf_vowel(rds[i], 140, 2.0, rate, &truth);
    FeatureConfig config;
    const FeatureTrack t = compute_features_samples(s.data(), s.size(), 1, rate, config);
    double sn = 0, sp = 0;
    int n = 0;
    for (long k = 3; k + 3 < t.values.rows(); ++k) {
      ASSERT_TRUE(t.speaking[static_cast<size_t>(k)]) << "frame " << k;
      sn += t.values(k, FeatureTrack::kNaq);
      sp += t.values(k, FeatureTrack::kPeakSlope);
      ++n;
    }
    naq[i] = sn / n;
    ps[i] = sp / n;
    std::cout << "Rd " << rds[i] << ": true NAQ " << truth << ", pipeline NAQ " << naq[i] << ", peak slope " << ps[i]
              << "\n";
    EXPECT_NEAR(naq[i] / truth, 1.0, 0.10) << "Rd " << rds[i];
  }
  EXPECT_LT(ps[0], ps[1]) << "breathy " << ps[0] << " modal " << ps[1];
  EXPECT_LT(ps[1], ps[2]) << "modal " << ps[1] << " tense " << ps[2];
  EXPECT_GT(naq[0], naq[1]);
  EXPECT_GT(naq[1], naq[2]);
}

TEST(AudioPeakSlope, ImpulseIsFlatAndTiltIsNegative) {
  PeakSlopeAnalyzer wavelets(16000, 160);
  std::vector<float> seg(static_cast<size_t>(wavelets.segment_length()), 0.0f);
  seg[static_cast<size_t>(wavelets.margin() + 80)] = 1.0f;
  float m[kPeakSlopeBands];
  wavelets.analyze(seg.data(), m);
  for (int b = 0; b < kPeakSlopeBands; ++b) EXPECT_NEAR(m[b], 1.0, 1e-6) << "band " << b;
  EXPECT_NEAR(peak_slope(m), 0.0, 1e-6);
  // A one-pole low-pass of the impulse (spectral tilt) gives a negative slope.
  float prev = 0;
  for (float& v : seg) v = prev = v + 0.95f * prev;
  wavelets.analyze(seg.data(), m);
  EXPECT_LT(peak_slope(m), -0.1);
}
