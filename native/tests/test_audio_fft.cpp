// SPDX-License-Identifier: GPL-3.0-or-later
// RealFft against the direct DFT (the brute-force oracle) for power-of-two, n = 2 mod 4, odd and prime sizes,
// the round trip inverse(forward(x)) = n x, and the c2r convention for the DC/Nyquist imaginary parts. This
// file is compiled twice (native/tests/CMakeLists.txt): against the build's FFT (COVERBAL_FFT) and against the
// other implementation, so both backends are held to the same oracle on every machine that has both.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "audio/dsp.h"
#include "portable_random.h"

namespace {

using coverbal::audio::RealFft;
using cd = std::complex<double>;

std::vector<cd> direct_dft(const std::vector<double>& x) {
  const size_t n = x.size();
  std::vector<cd> out(n / 2 + 1);
  const double two_pi = 6.283185307179586476925286766559;
  for (size_t k = 0; k <= n / 2; ++k) {
    cd s = 0;
    for (size_t t = 0; t < n; ++t) {
      // The angle reduced exactly in integers first: keeps the oracle at rounding level for large n.
      const double angle = -two_pi * static_cast<double>((k * t) % n) / static_cast<double>(n);
      s += x[t] * cd(std::cos(angle), std::sin(angle));
    }
    out[k] = s;
  }
  return out;
}

std::vector<double> noise(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  coverbal::testing::normal_distribution<double> g;
  std::vector<double> x(n);
  for (double& v : x) v = g(rng);
  return x;
}

class RealFftSizes : public ::testing::TestWithParam<int> {};

TEST_P(RealFftSizes, ForwardMatchesDirectDft) {
  const int n = GetParam();
  const std::vector<double> x = noise(static_cast<size_t>(n), 7u + static_cast<unsigned>(n));
  RealFft fft(n);
  std::vector<cd> got(static_cast<size_t>(n / 2 + 1), cd(1e300, 1e300));
  fft.forward(x.data(), got.data());
  const std::vector<cd> want = direct_dft(x);
  double scale = 0;
  for (const cd& w : want) scale = std::max(scale, std::abs(w));
  for (size_t k = 0; k < want.size(); ++k) {
    ASSERT_NEAR(std::abs(got[k] - want[k]), 0.0, 1e-12 * scale * std::log2(n + 1.0))
        << "n " << n << " bin " << k << " (" << RealFft::backend() << ")";
  }
}

TEST_P(RealFftSizes, InverseOfForwardIsNTimesInput) {
  const int n = GetParam();
  const std::vector<double> x = noise(static_cast<size_t>(n), 99u + static_cast<unsigned>(n));
  RealFft fft(n);
  std::vector<cd> spectrum(static_cast<size_t>(n / 2 + 1));
  std::vector<double> back(static_cast<size_t>(n), 1e300);
  fft.forward(x.data(), spectrum.data());
  const std::vector<cd> kept = spectrum;
  fft.inverse(spectrum.data(), back.data());
  for (size_t k = 0; k < spectrum.size(); ++k) ASSERT_EQ(spectrum[k], kept[k]) << "inverse changed its input";
  for (int t = 0; t < n; ++t) {
    ASSERT_NEAR(back[static_cast<size_t>(t)], n * x[static_cast<size_t>(t)], 1e-11 * n) << "n " << n << " t " << t;
  }
  // Repeated use of one plan gives the same answer (no state carried between calls).
  std::vector<cd> again(spectrum.size());
  fft.forward(x.data(), again.data());
  for (size_t k = 0; k < again.size(); ++k) ASSERT_EQ(again[k], kept[k]);
}

TEST_P(RealFftSizes, InverseIgnoresImaginaryDcAndNyquist) {
  const int n = GetParam();
  std::vector<cd> spectrum(static_cast<size_t>(n / 2 + 1), cd(0, 0));
  spectrum[0] = cd(2.0, 5.0);  // the imaginary 5 does not exist in a real signal's spectrum
  if (n % 2 == 0) spectrum.back() = cd(1.0, -3.0);
  RealFft fft(n);
  std::vector<double> out(static_cast<size_t>(n));
  fft.inverse(spectrum.data(), out.data());
  for (int t = 0; t < n; ++t) {
    const double want = 2.0 + (n % 2 == 0 ? (t % 2 == 0 ? 1.0 : -1.0) : 0.0);
    ASSERT_NEAR(out[static_cast<size_t>(t)], want, 1e-12 * n) << "n " << n << " t " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, RealFftSizes, ::testing::Values(2, 3, 4, 5, 6, 8, 10, 12, 17, 30, 64, 97, 128, 200,
                                                                 256, 480, 512, 1000, 1024, 2048, 4096));

TEST(RealFft, RejectsSizesBelowTwo) {
  EXPECT_THROW(RealFft(1), std::invalid_argument);
  EXPECT_THROW(RealFft(0), std::invalid_argument);
}

TEST(RealFft, IsTheBackendThisProgramWasBuiltFor) {
  EXPECT_STREQ(RealFft::backend(), COVERBAL_EXPECTED_FFT);  // native/tests/CMakeLists.txt says which
}

}  // namespace
