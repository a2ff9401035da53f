// SPDX-License-Identifier: GPL-3.0-or-later
// StreamResampler (audio/resampler.h): pushed in any cut, the same samples as the file reader's conversion of the
// same signal (audio/decode.h memory_source), for 48 and 44.1 kHz into 16 kHz and 8 kHz up to 16 kHz; a tone
// keeps its frequency and level; equal rates pass through; what is held back stays bounded; bad rates.
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "audio/decode.h"
#include "audio/resampler.h"

using coverbal::audio::StreamResampler;

namespace {

std::vector<float> chirp(double seconds, double rate) {
  std::vector<float> x(static_cast<size_t>(seconds * rate));
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    x[i] = static_cast<float>(0.5 * std::sin(2 * M_PI * (100 + 600 * t) * t) + 0.1 * std::sin(2 * M_PI * 1500 * t));
  }
  return x;
}

std::vector<float> pushed(const std::vector<float>& x, double in_rate, double out_rate, size_t chunk) {
  StreamResampler r(in_rate, out_rate);
  std::vector<float> out;
  for (size_t i = 0; i < x.size(); i += chunk) r.push(x.data() + i, std::min(chunk, x.size() - i), out);
  r.finish(out);
  return out;
}

}  // namespace

TEST(AudioResampler, PushedInAnyCutItIsTheFileReadersConversion) {
  for (double in_rate : {48000.0, 44100.0, 8000.0}) {
    const std::vector<float> x = chirp(2.0, in_rate);
    auto source = coverbal::audio::memory_source(x.data(), x.size(), 1, in_rate, 16000);
    const std::vector<float> reference = coverbal::audio::read_all(*source);
    for (size_t chunk : {size_t{1}, size_t{160}, size_t{441}, size_t{4800}, x.size()}) {
      const std::vector<float> got = pushed(x, in_rate, 16000, chunk);
      ASSERT_EQ(got.size(), reference.size()) << in_rate << " Hz, push size " << chunk;
      EXPECT_EQ(got, reference) << in_rate << " Hz, push size " << chunk;
    }
  }
}

TEST(AudioResampler, AToneKeepsItsFrequencyAndLevel) {
  const double in_rate = 48000, f = 440;
  std::vector<float> x(static_cast<size_t>(in_rate));
  for (size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(0.5 * std::sin(2 * M_PI * f * static_cast<double>(i) / in_rate));
  const std::vector<float> y = pushed(x, in_rate, 16000, 480);
  ASSERT_NEAR(static_cast<double>(y.size()), 16000.0, 2.0);
  double worst = 0;
  for (size_t k = 800; k + 800 < y.size(); ++k)  // away from the ends' filter transients
    worst = std::max(worst, std::abs(y[k] - 0.5 * std::sin(2 * M_PI * f * static_cast<double>(k) / 16000)));
  EXPECT_LT(worst, 2e-3);
}

TEST(AudioResampler, EqualRatesPassThroughAndTheHeldBackPartIsBounded) {
  const std::vector<float> x = chirp(1.0, 16000);
  EXPECT_EQ(pushed(x, 16000, 16000, 333), x);
  StreamResampler r(48000, 16000);
  std::vector<float> out;
  const std::vector<float> y = chirp(3.0, 48000);
  double most = 0;
  for (size_t i = 0; i < y.size(); i += 480) {
    r.push(y.data() + i, 480, out);
    most = std::max(most, r.held_samples());
  }
  // The converter's filter holds back a few dozen output samples (46 when written: 3 ms at 16 kHz).
  std::printf("48 kHz -> 16 kHz: at most %.1f output samples held back\n", most);
  EXPECT_GT(most, 0.0);
  EXPECT_LT(most, 160.0);
  r.finish(out);
  EXPECT_NEAR(static_cast<double>(out.size()), 48000.0, 2.0);
}

TEST(AudioResampler, BadRatesAreRefused) {
  EXPECT_THROW(StreamResampler(0, 16000), std::invalid_argument);
  EXPECT_THROW(StreamResampler(48000, std::nan("")), std::invalid_argument);
  EXPECT_THROW(StreamResampler(1e9, 16000), std::invalid_argument);
}
