// GoogleTest checks of the platform smoke project; SMOKE_AUDIO (environment) names a sound file to read too.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "smoke_core.h"

#include <gtest/gtest.h>
#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

TEST(Smoke, FlacRoundTrip) {
  const auto path = std::filesystem::temp_directory_path() / "coverbal-smoke-test.flac";
  smoke::write_flac_sine(path.u8string(), 22050);
  const smoke::Audio audio = smoke::read_audio(path.u8string());
  std::filesystem::remove(path);
  EXPECT_EQ(audio.frames, 22050);
  EXPECT_EQ(audio.rate, 22050);
  EXPECT_EQ(audio.channels, 1);
  // The energy of a 0.5-amplitude sine over one second: 0.125 per sample.
  EXPECT_NEAR(smoke::energy(audio.mono, 3) / 22050.0, 0.125, 1e-3);
}

// Ogg Vorbis and Ogg Opus are lossy: the frame count and the rate come back, the energy only roughly.
TEST(Smoke, OggRoundTrips) {
  for (int subtype : {SF_FORMAT_VORBIS, SF_FORMAT_OPUS}) {
    const int rate = subtype == SF_FORMAT_OPUS ? 48000 : 44100;
    ASSERT_TRUE(smoke::format_supported(SF_FORMAT_OGG | subtype, rate)) << "subtype " << subtype;
    const auto path = std::filesystem::temp_directory_path() / "coverbal-smoke-test.ogg";
    smoke::write_sine(path.u8string(), rate, SF_FORMAT_OGG | subtype);
    const smoke::Audio audio = smoke::read_audio(path.u8string());
    std::filesystem::remove(path);
    EXPECT_EQ(audio.rate, rate);
    EXPECT_NEAR(static_cast<double>(audio.frames), rate, rate * 0.01);
    EXPECT_NEAR(smoke::energy(audio.mono, 2) / static_cast<double>(audio.frames), 0.125, 0.02);
  }
}

// Built with FLAC, Ogg and MPEG (libmpg123 and libmp3lame, scripts/platforms/deps.sh).
TEST(Smoke, MajorFormats) {
  const std::vector<int> majors = smoke::major_formats();
  auto has = [&](int format) { return std::find(majors.begin(), majors.end(), format) != majors.end(); };
  EXPECT_TRUE(has(SF_FORMAT_FLAC));
  EXPECT_TRUE(has(SF_FORMAT_OGG));
  EXPECT_TRUE(has(SF_FORMAT_WAV));
  EXPECT_TRUE(has(SF_FORMAT_MPEG));
}

// MP3: libsndfile's MPEG layer III, encoded by libmp3lame and decoded by libmpg123, in memory through
// sf_open_virtual (as the core's audio code does) and from a file through sf_open. Lossy: the length comes back
// within the codec's padding, the waveform by its correlation with the original (at lag 0: libmpg123's gapless
// decoding takes LAME's encoder delay off again, as read from the LAME tag that libsndfile writes on closing).
TEST(Smoke, Mp3RoundTrip) {
  constexpr int rate = 16000;
  constexpr int format = SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III;
  // At 16 kHz (MPEG-2 layer III) a frame is 576 samples; LAME's encoder delay is 576 + 529 samples.
  constexpr double padding = 576 + 576 + 529;
  ASSERT_TRUE(smoke::format_supported(format, rate));
  const std::vector<float> tone = smoke::sine(rate);
  const std::vector<unsigned char> mp3 = smoke::encode_in_memory(tone, rate, format);
  ASSERT_GT(mp3.size(), 1000u);
  const smoke::Audio audio = smoke::decode_in_memory(mp3);
  EXPECT_EQ(audio.rate, rate);
  EXPECT_EQ(audio.channels, 1);
  EXPECT_EQ(audio.format & SF_FORMAT_TYPEMASK, SF_FORMAT_MPEG);
  EXPECT_EQ(audio.format & SF_FORMAT_SUBMASK, SF_FORMAT_MPEG_LAYER_III);
  EXPECT_NEAR(static_cast<double>(audio.frames), rate, padding);
  EXPECT_GT(smoke::correlation(tone, audio.mono), 0.9);
  // The same bytes as an .mp3 file.
  const auto path = std::filesystem::temp_directory_path() / "coverbal-smoke-test.mp3";
  {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(mp3.data()), static_cast<std::streamsize>(mp3.size()));
    ASSERT_TRUE(out.good());
  }
  const smoke::Audio file = smoke::read_audio(path.u8string());
  std::filesystem::remove(path);
  EXPECT_EQ(file.frames, audio.frames);
  EXPECT_EQ(file.format, audio.format);
  EXPECT_GT(smoke::correlation(tone, file.mono), 0.9);
  std::printf("mp3: %zu bytes, %lld frames decoded of %d, correlation %.4f\n", mp3.size(),
              static_cast<long long>(audio.frames), rate, smoke::correlation(tone, audio.mono));
}

TEST(Smoke, ResampleLength) {
  std::vector<float> x(16000, 0.25f);
  EXPECT_NEAR(static_cast<double>(smoke::resample(x, 3.0).size()), 48000.0, 64.0);
}

TEST(Smoke, DpotrfMatchesEigen) { EXPECT_LT(smoke::cholesky_difference(12), 1e-10); }

TEST(Smoke, ThreadsAgree) {
  std::vector<float> x(100001);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<float>(std::sin(0.001 * static_cast<double>(i)));
  EXPECT_NEAR(smoke::energy(x, 1), smoke::energy(x, 7), 1e-6 * smoke::energy(x, 1));
}

TEST(Smoke, GivenAudioFile) {
  const char* path = std::getenv("SMOKE_AUDIO");
  if (!path || !*path) GTEST_SKIP() << "SMOKE_AUDIO not set";
  const smoke::Audio audio = smoke::read_audio(path);
  EXPECT_GT(audio.frames, 0);
  EXPECT_GT(audio.rate, 0);
}
