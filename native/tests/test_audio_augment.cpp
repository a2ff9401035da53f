// SPDX-License-Identifier: GPL-3.0-or-later
// Training augmentation (audio/augment.h): each degradation against what it promises, measured independently
// of the code that made it (SNR from the difference signal, RT60 from the decay, band and colour from
// periodograms, speed from zero crossings), plus determinism and the text form.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "audio/augment.h"
#include "synthetic_takes.h"
#include "portable_random.h"

namespace coverbal {
namespace {

using audio::Degradation;
constexpr double kRate = 16000;

double snr_db(const std::vector<float>& clean, const std::vector<float>& noisy) {
  double p = 0;
  for (size_t i = 0; i < clean.size(); ++i) p += static_cast<double>(noisy[i] - clean[i]) * (noisy[i] - clean[i]);
  p /= static_cast<double>(clean.size());
  return 10 * std::log10(audio::active_speech_power(clean.data(), clean.size(), kRate) / p);
}

// Mean periodogram power (Hann, 4096-point segments) in [lo, hi) Hz, by a direct DFT of the bins needed.
double band_power(const std::vector<float>& x, double lo, double hi) {
  const int n = 4096;
  double sum = 0;
  int count = 0;
  for (size_t start = 0; start + n <= x.size(); start += n) {
    for (int k = static_cast<int>(std::ceil(lo * n / kRate)); k < hi * n / kRate; k += 3) {
      std::complex<double> acc = 0;
      for (int i = 0; i < n; ++i) {
        const double w = 0.5 - 0.5 * std::cos(2 * M_PI * (i + 0.5) / n);
        acc += w * x[start + i] * std::polar(1.0, -2 * M_PI * k * i / n);
      }
      sum += std::norm(acc);
      ++count;
    }
  }
  return sum / count;
}

std::vector<float> tone(double hz, double seconds, double amplitude = 0.5) {
  std::vector<float> x(static_cast<size_t>(seconds * kRate));
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(amplitude * std::sin(2 * M_PI * hz * i / kRate));
  return x;
}

double rms_db(const std::vector<float>& x, size_t skip) {
  double s = 0;
  for (size_t i = skip; i < x.size(); ++i) s += static_cast<double>(x[i]) * x[i];
  return 10 * std::log10(s / static_cast<double>(x.size() - skip));
}

TEST(AudioAugment, NoiseOfEveryColourHasTheRequestedSnrOnActiveSpeech) {
  const std::vector<float> speech = testing::synthetic_speech(10.0, 16000, 3);
  for (const char* colour : {"white", "pink", "brown"}) {
    for (double snr : {0.0, 10.0, 20.0, 30.0}) {
      const Degradation d = Degradation::parse(std::string(colour) + ":" + std::to_string(snr));
      const std::vector<float> y = audio::degrade(speech, kRate, d, 7);
      ASSERT_EQ(y.size(), speech.size());
      EXPECT_NEAR(snr_db(speech, y), snr, 0.5) << d.name();
    }
  }
}

TEST(AudioAugment, NoiseColoursHaveTheirSpectralSlopes) {
  // dB per octave between octave bands centred on 250 Hz and 4 kHz (four octaves apart).
  for (auto [colour, slope] : {std::pair{audio::NoiseColour::kWhite, 0.0}, std::pair{audio::NoiseColour::kPink, -3.0},
                               std::pair{audio::NoiseColour::kBrown, -6.0}}) {
    const std::vector<float> w = audio::coloured_noise(static_cast<size_t>(4 * kRate), kRate, colour, 5);
    double power = 0;
    for (float v : w) power += static_cast<double>(v) * v;
    EXPECT_NEAR(power / w.size(), 1.0, 1e-4);
    const double low = band_power(w, 250 / std::sqrt(2.0), 250 * std::sqrt(2.0));
    const double high = band_power(w, 4000 / std::sqrt(2.0), 4000 * std::sqrt(2.0));
    EXPECT_NEAR(10 * std::log10(high / low) / 4.0, slope, 0.5) << static_cast<int>(colour);
  }
}

TEST(AudioAugment, RoomImpulseResponsesHaveTheRequestedRt60) {
  for (double rt60 : {0.2, 0.3, 0.5, 0.8, 1.2}) {
    for (uint64_t seed = 1; seed <= 4; ++seed) {
      const std::vector<float> h = audio::room_impulse_response(kRate, rt60, seed);
      EXPECT_NEAR(audio::reverberation_time(h, kRate), rt60, 0.2 * rt60) << rt60 << " seed " << seed;
      EXPECT_EQ(h[0], 1.0f);  // the direct path
    }
  }
}

TEST(AudioAugment, ReverberationTimeOfAKnownExponentialDecay) {
  // A noiseless exponential of known RT60 (the oracle for the Schroeder fit itself).
  std::vector<float> h(static_cast<size_t>(kRate));
  for (size_t i = 0; i < h.size(); ++i) h[i] = static_cast<float>(std::pow(10.0, -3.0 * (i / kRate) / 0.6));
  EXPECT_NEAR(audio::reverberation_time(h, kRate), 0.6, 0.01);
  EXPECT_THROW(audio::reverberation_time(std::vector<float>(100, 0.0f), kRate), std::invalid_argument);
}

TEST(AudioAugment, FftConvolutionMatchesTheDirectSum) {
  std::mt19937 rng(1);
  coverbal::testing::normal_distribution<float> g(0.f, 1.f);
  for (auto [n, m] : {std::pair{1, 1}, std::pair{5, 9}, std::pair{3000, 700}, std::pair{20000, 3000}}) {
    std::vector<float> x(static_cast<size_t>(n)), h(static_cast<size_t>(m));
    for (float& v : x) v = g(rng);
    for (float& v : h) v = g(rng);
    const std::vector<float> y = audio::convolve(x, h);
    ASSERT_EQ(y.size(), x.size());
    for (int t = 0; t < n; t += std::max(1, n / 97)) {
      double direct = 0;
      for (int k = 0; k < m && k <= t; ++k) direct += static_cast<double>(h[k]) * x[t - k];
      EXPECT_NEAR(y[t], direct, 1e-3 * (1 + std::abs(direct))) << n << " " << m << " t " << t;
    }
  }
}

TEST(AudioAugment, ReverberationKeepsLengthAndActiveLevel) {
  const std::vector<float> speech = testing::synthetic_speech(6.0, 16000, 4);
  const std::vector<float> y = audio::degrade(speech, kRate, Degradation::parse("room:0.8"), 2);
  ASSERT_EQ(y.size(), speech.size());
  EXPECT_NEAR(audio::active_speech_power(y.data(), y.size(), kRate),
              audio::active_speech_power(speech.data(), speech.size(), kRate), 1e-3);
  // The room fills the pause after 4.5 s: 100 ms later the clean take is silent, the copy is not.
  const size_t i = static_cast<size_t>(4.6 * kRate);
  std::vector<float> a(speech.begin() + i, speech.begin() + i + 800), b(y.begin() + i, y.begin() + i + 800);
  EXPECT_GT(rms_db(b, 0) - rms_db(a, 0), 30.0);
}

TEST(AudioAugment, TelephoneBandPassesSpeechAndStopsTheRest) {
  const Degradation d = Degradation::parse("telephone");
  EXPECT_EQ(d.name(), "band:300-3400");
  const size_t settle = static_cast<size_t>(0.1 * kRate);
  auto attenuation = [&](double hz) {
    const std::vector<float> x = tone(hz, 1.0);
    return rms_db(x, settle) - rms_db(audio::degrade(x, kRate, d, 0), settle);
  };
  EXPECT_LT(std::abs(attenuation(1000)), 0.5);
  EXPECT_GT(attenuation(100), 30.0);
  EXPECT_GT(attenuation(7000), 20.0);
  EXPECT_NEAR(attenuation(300), 3.0, 0.5);   // -3 dB at each Butterworth edge
  EXPECT_NEAR(attenuation(3400), 3.0, 0.5);
}

TEST(AudioAugment, GainIsExact) {
  const std::vector<float> x = tone(440, 0.1);
  const std::vector<float> y = audio::degrade(x, kRate, Degradation::parse("gain:-12"), 0);
  for (size_t i = 0; i < x.size(); ++i) EXPECT_NEAR(y[i], x[i] * std::pow(10.0, -0.6), 1e-7);
}

TEST(AudioAugment, SpeedScalesDurationAndPitch) {
  for (double factor : {0.9, 1.1}) {
    const std::vector<float> x = tone(200, 2.0);
    const std::vector<float> y = audio::degrade(x, kRate, Degradation::parse("speed:" + std::to_string(factor)), 0);
    EXPECT_EQ(y.size(), static_cast<size_t>(std::lround(x.size() / factor)));
    int crossings = 0;
    const size_t a = y.size() / 4, b = 3 * y.size() / 4;
    for (size_t i = a + 1; i < b; ++i) crossings += (y[i - 1] < 0) != (y[i] < 0);
    const double hz = crossings / 2.0 / ((b - a) / kRate);
    EXPECT_NEAR(hz, 200 * factor, 1.0) << factor;
    EXPECT_DOUBLE_EQ(Degradation::parse("speed:" + std::to_string(factor)).time_scale(), factor);
  }
}

TEST(AudioAugment, CodecsHitTheirBitRateAndStayAligned) {
  const std::vector<float> speech = testing::synthetic_speech(8.0, 16000, 6);
  for (auto [name, codec] : {std::pair{"mp3", audio::Codec::kMp3}, std::pair{"ogg", audio::Codec::kOgg},
                             std::pair{"opus", audio::Codec::kOpus}}) {
    for (double kbps : {codec == audio::Codec::kMp3 ? 24.0 : 32.0, 48.0}) {
      if (codec != audio::Codec::kMp3 && kbps > 40) continue;  // both ends for one codec, one rate for the others
      const audio::CodecRoundTrip r = audio::codec_round_trip(speech, kRate, codec, kbps);
      std::cout << name << " asked " << kbps << " kbit/s, got " << r.kbps << "\n";
      ASSERT_EQ(r.samples.size(), speech.size()) << name;
      EXPECT_NEAR(r.kbps, kbps, 0.3 * kbps) << name << " at " << kbps;
      // Aligned and close, but not the input: correlation at lag 0, SNR of the coding error.
      double xy = 0, xx = 0, yy = 0, err = 0;
      for (size_t i = 0; i < speech.size(); ++i) {
        xy += static_cast<double>(speech[i]) * r.samples[i];
        xx += static_cast<double>(speech[i]) * speech[i];
        yy += static_cast<double>(r.samples[i]) * r.samples[i];
        err += (static_cast<double>(speech[i]) - r.samples[i]) * (speech[i] - r.samples[i]);
      }
      EXPECT_GT(xy / std::sqrt(xx * yy), 0.9) << name << " at " << kbps;
      EXPECT_GT(err, 0.0) << name;
      EXPECT_EQ(audio::degrade(speech, kRate, Degradation::parse(std::string(name) + ":" + std::to_string(kbps)), 0),
                r.samples);
    }
  }
  EXPECT_THROW(Degradation::parse("mp3:2"), std::invalid_argument);
  EXPECT_EQ(Degradation::parse("opus:24").name(), "opus:24");
}

TEST(AudioAugment, SeedsAreDeterministicAndIndependent) {
  const std::vector<float> speech = testing::synthetic_speech(3.0, 16000, 5);
  const Degradation d = Degradation::parse("pink:10");
  EXPECT_EQ(audio::degrade(speech, kRate, d, 9), audio::degrade(speech, kRate, d, 9));
  EXPECT_NE(audio::degrade(speech, kRate, d, 9), audio::degrade(speech, kRate, d, 10));
  EXPECT_NE(audio::copy_seed(0, 0, 1), audio::copy_seed(0, 1, 0));
  EXPECT_NE(audio::copy_seed(0, 0, 0), audio::copy_seed(1, 0, 0));
  EXPECT_EQ(audio::copy_seed(3, 2, 1), audio::copy_seed(3, 2, 1));
  // Silence gets no noise (no speech level to set it against), and an empty input stays empty.
  const std::vector<float> silence(1000, 0.0f);
  EXPECT_EQ(audio::degrade(silence, kRate, d, 1), silence);
  for (const char* name : {"white:10", "room:0.3", "telephone", "gain:3", "speed:1.1", "ogg:32"})
    EXPECT_TRUE(audio::degrade({}, kRate, Degradation::parse(name), 1).empty()) << name;
}

TEST(AudioAugment, SpecsRoundTripAndBadOnesSayWhy) {
  const audio::AugmentConfig standard = audio::AugmentConfig::standard();
  EXPECT_GE(standard.copies.size(), 8u);
  EXPECT_EQ(audio::AugmentConfig::parse(standard.spec()).spec(), standard.spec());
  EXPECT_EQ(audio::AugmentConfig::parse("standard").spec(), standard.spec());
  EXPECT_TRUE(audio::AugmentConfig::parse("none").empty());
  EXPECT_EQ(audio::AugmentConfig().spec(), "none");
  EXPECT_EQ(audio::AugmentConfig::parse(" white:20 , room:0.5,band:200-3000 ").spec(), "white:20,room:0.5,band:200-3000");
  for (auto [spec, says] : {std::pair{"white:abc", "'abc' is not a number"}, std::pair{"room:10", "RT60"},
                            std::pair{"hum:3", "unknown kind 'hum'"}, std::pair{"band:3400-300", "low < high"},
                            std::pair{"white:20,,room:0.3", "empty item"}, std::pair{"speed:3", "0.5..2"},
                            std::pair{"white", "is not a degradation"}, std::pair{"white:nan", "not a number"}}) {
    try {
      audio::AugmentConfig::parse(spec);
      ADD_FAILURE() << spec;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << spec << ": " << e.what();
    }
  }
}

}  // namespace
}  // namespace coverbal
