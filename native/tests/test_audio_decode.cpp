// SPDX-License-Identifier: GPL-3.0-or-later
// Audio input: files written by libsndfile in many encodings, mix-down, resampling alignment, and bad input
// (missing, empty, non-audio, truncated, garbage, one sample) that must give a clear error or a valid result.
#include <gtest/gtest.h>

#include <sndfile.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>

#include "audio/decode.h"
#include "audio/features.h"
#include "common/error.h"

using namespace coverbal;
using namespace coverbal::audio;

namespace {

// One fresh folder per test program, removed (with what the tests wrote there) when the program ends.
const std::filesystem::path& temp_dir() {
  struct Folder {
    std::filesystem::path path;
    Folder() {
      std::random_device rd;
      for (int attempt = 0; attempt < 100 && path.empty(); ++attempt) {
        const auto p = std::filesystem::temp_directory_path() / ("coverbal_test_audio_" + std::to_string(rd()));
        std::error_code ec;
        if (std::filesystem::create_directory(p, ec)) path = p;
      }
      if (path.empty()) throw std::runtime_error("cannot create a temporary folder");
    }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path;
}

// Writes `frames` of a stereo 440 Hz tone (left 0.6, right 0.4: the mix-down is 0.5) at `rate`.
bool write_tone(const std::string& path, int format, int rate, int frames) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 2;
  info.format = format;
  if (!sf_format_check(&info)) return false;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) return false;
  std::vector<float> x(static_cast<size_t>(2 * frames));
  for (int i = 0; i < frames; ++i) {
    const double s = std::sin(2 * M_PI * 440.0 * i / rate);
    x[static_cast<size_t>(2 * i)] = static_cast<float>(0.6 * s);
    x[static_cast<size_t>(2 * i + 1)] = static_cast<float>(0.4 * s);
  }
  sf_writef_float(f, x.data(), frames);
  sf_close(f);
  return true;
}

struct FormatCase {
  const char* name;
  int format;
  double max_error;  // sample-wise against the ideal tone at 16 kHz (lossless formats)
  bool lossy;
};

}  // namespace

class AudioDecodeFormats : public ::testing::TestWithParam<FormatCase> {};

TEST_P(AudioDecodeFormats, ReadsMixesAndResamplesAligned) {
  const FormatCase c = GetParam();
  const std::string path = (temp_dir() / (std::string("tone_") + c.name)).string();
  const int rate = 44100;
  if (!write_tone(path, c.format, rate, rate)) GTEST_SKIP() << c.name << ": this libsndfile cannot write it";
  auto source = open_file_source(path, 16000);
  EXPECT_EQ(source->info().channels, 2);
  EXPECT_EQ(source->info().source_rate, rate);
  const std::vector<float> y = read_all(*source);
  ASSERT_NEAR(static_cast<double>(y.size()), 16000.0, c.lossy ? 2000.0 : 2.0) << c.name;
  if (!c.lossy) {
    double worst = 0;
    for (size_t k = 200; k + 200 < y.size(); ++k)
      worst = std::max(worst, std::abs(y[k] - 0.5 * std::sin(2 * M_PI * 440.0 * static_cast<double>(k) / 16000.0)));
    EXPECT_LT(worst, c.max_error) << c.name << ": resampled, mixed tone differs from the ideal (misaligned?)";
  } else {  // lossy codecs add delay and noise: compare the RMS level
    double e = 0;
    size_t n = 0;
    for (size_t k = 2000; k + 2000 < y.size(); ++k, ++n) e += static_cast<double>(y[k]) * y[k];
    EXPECT_NEAR(std::sqrt(e / static_cast<double>(n)), 0.5 / std::sqrt(2.0), 0.03) << c.name;
  }
  // Rewind replays the same samples.
  source->rewind();
  const std::vector<float> again = read_all(*source);
  ASSERT_EQ(again.size(), y.size());
  for (size_t k = 0; k < y.size(); k += 97) EXPECT_EQ(again[k], y[k]) << k;
}

INSTANTIATE_TEST_SUITE_P(
    Formats, AudioDecodeFormats,
    ::testing::Values(FormatCase{"u8.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_U8, 0.02, false},
                      FormatCase{"s16.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 2e-3, false},
                      FormatCase{"s24.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_24, 2e-3, false},
                      FormatCase{"s32.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_32, 2e-3, false},
                      FormatCase{"f32.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 2e-3, false},
                      FormatCase{"f64.wav", SF_FORMAT_WAV | SF_FORMAT_DOUBLE, 2e-3, false},
                      FormatCase{"s16.aiff", SF_FORMAT_AIFF | SF_FORMAT_PCM_16, 2e-3, false},
                      FormatCase{"s16.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 2e-3, false},
                      FormatCase{"s24.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_24, 2e-3, false},
                      FormatCase{"vorbis.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 0, true},
                      // Skipped (not failed) where libsndfile was built without LAME/mpg123.
                      FormatCase{"layer3.mp3", SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III, 0, true}),
    [](const ::testing::TestParamInfo<FormatCase>& i) {
      std::string n = i.param.name;
      for (char& ch : n)
        if (ch == '.') ch = '_';
      return n;
    });

TEST(AudioDecode, BadFilesGiveInputErrorsNamingTheFile) {
  const auto dir = temp_dir();
  const std::string missing = (dir / "missing.wav").string();
  const std::string empty = (dir / "empty.wav").string();
  const std::string text = (dir / "text.wav").string();
  const std::string garbage = (dir / "garbage.wav").string();
  std::ofstream(empty).close();
  std::ofstream(text) << "this is not audio, just some text\n";
  {
    std::ofstream g(garbage, std::ios::binary);
    g << "RIFF\x24\x08\x00\x00WAVEfmt ";
    std::mt19937 rng(3);
    for (int i = 0; i < 3000; ++i) g.put(static_cast<char>(rng() & 0xff));
  }
  FeatureConfig config;
  for (const std::string& p : {missing, empty, text, garbage}) {
    try {
      const FeatureTrack t = compute_features_file(p, config);
      // A reader may accept the garbage as some header; then the result must still be well formed.
      EXPECT_EQ(t.values.rows(), motion_frame_count(t.duration_s, config.fps)) << p;
      EXPECT_TRUE(t.values.allFinite()) << p;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << "message should name the file: " << e.what();
    }
  }
  EXPECT_THROW(compute_features_file(missing, config), InputError);
  EXPECT_THROW(compute_features_file(empty, config), InputError);
  EXPECT_THROW(compute_features_file(text, config), InputError);
}

TEST(AudioDecode, TruncatedFileIsReadAsFarAsItGoesWithAWarning) {
  const std::string path = (temp_dir() / "truncated.wav").string();
  ASSERT_TRUE(write_tone(path, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 16000));
  std::filesystem::resize_file(path, 44 + 4 * 8000 + 3);  // header + half the frames + a torn frame
  FeatureConfig config;
  const FeatureTrack t = compute_features_file(path, config);
  EXPECT_TRUE(t.values.allFinite());
  EXPECT_NEAR(t.duration_s, 0.5, 1e-3);
  EXPECT_EQ(t.values.rows(), motion_frame_count(t.duration_s, config.fps));
  ASSERT_EQ(t.source.warnings.size(), 1u);
  const std::string& w = t.source.warnings[0];
  EXPECT_EQ(w.rfind(path, 0), 0u) << w;
  EXPECT_NE(w.find("shorter than the file's header says"), std::string::npos) << w;
  EXPECT_NE(w.find("read 0.50 s, 50 % of the 1.00 s it declares"), std::string::npos) << w;
  // A complete file carries no warning.
  const std::string whole = (temp_dir() / "whole.wav").string();
  ASSERT_TRUE(write_tone(whole, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 16000));
  EXPECT_TRUE(compute_features_file(whole, config).source.warnings.empty());
}

TEST(AudioDecode, FloatFilesWithNonFiniteOrHugeSamplesAreRefusedNamingTheSample) {
  for (const float bad : {std::nanf(""), INFINITY, 3e37f}) {
    const std::string path = (temp_dir() / "bad_float.wav").string();
    SF_INFO info{};
    info.samplerate = 16000;
    info.channels = 1;
    info.format = SF_FORMAT_WAV | SF_FORMAT_FLOAT;
    SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
    ASSERT_NE(f, nullptr);
    std::vector<float> x(16000, 0.1f);
    x[777] = bad;
    sf_command(f, SFC_SET_NORM_FLOAT, nullptr, SF_FALSE);
    ASSERT_EQ(sf_writef_float(f, x.data(), 16000), 16000);
    sf_close(f);
    try {
      compute_features_file(path, FeatureConfig{});
      FAIL() << "accepted a float file holding " << bad;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(path, 0), 0u) << msg;
      EXPECT_NE(msg.find("sample 777 is"), std::string::npos) << msg;
    }
  }
  // Float files a little beyond full scale are audio.
  std::vector<float> loud(16000);
  for (size_t i = 0; i < loud.size(); ++i) loud[i] = 2.5f * std::sin(0.05f * static_cast<float>(i));
  EXPECT_TRUE(compute_features_samples(loud.data(), loud.size(), 1, 16000, FeatureConfig{}).values.allFinite());
  loud[5] = 2e5f;
  EXPECT_THROW(compute_features_samples(loud.data(), loud.size(), 1, 16000, FeatureConfig{}), InputError);
}

TEST(AudioDecode, OneSampleAndSilentFilesGiveZeros) {
  const auto dir = temp_dir();
  for (int frames : {1, 8000}) {
    const std::string path = (dir / ("silent" + std::to_string(frames) + ".wav")).string();
    SF_INFO info{};
    info.samplerate = 16000;
    info.channels = 1;
    info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
    SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
    ASSERT_NE(f, nullptr);
    std::vector<short> zeros(static_cast<size_t>(frames), 0);
    sf_writef_short(f, zeros.data(), frames);
    sf_close(f);
    FeatureConfig config;
    const FeatureTrack t = compute_features_file(path, config);
    EXPECT_EQ(t.values.rows(), motion_frame_count(frames / 16000.0, 15.0));
    EXPECT_EQ(t.values.rows(), frames == 1 ? 1 : 8);
    EXPECT_TRUE((t.values.array() == 0).all());
    for (uint8_t s : t.speaking) EXPECT_EQ(s, 0);
  }
}

TEST(AudioDecode, MemorySourceChecksArguments) {
  std::vector<float> x(100, 0.0f);
  EXPECT_THROW(memory_source(x.data(), 50, 0, 16000, 16000), std::invalid_argument);
  EXPECT_THROW(memory_source(x.data(), 50, 2, 0, 16000), std::invalid_argument);
  EXPECT_THROW(memory_source(x.data(), 50, 2, std::nan(""), 16000), std::invalid_argument);
  EXPECT_THROW(memory_source(nullptr, 50, 1, 16000, 16000), std::invalid_argument);
  auto empty = memory_source(nullptr, 0, 1, 16000, 16000);
  EXPECT_TRUE(read_all(*empty).empty());
  // One verdict for audio without samples, in memory as in files: refused, naming the source.
  try {
    compute_features_samples(nullptr, 0, 1, 44100, FeatureConfig{}, {}, "take.wav (decoded)");
    FAIL() << "empty audio was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("take.wav (decoded): audio holds no samples"), std::string::npos) << e.what();
  }
}

TEST(AudioDecode, ClippedSamplesStayFiniteAndNonFiniteSamplesAreRefused) {
  std::vector<float> x(32000);
  for (size_t i = 0; i < x.size(); ++i) x[i] = std::sin(2 * M_PI * 150.0 * static_cast<double>(i) / 16000) > 0 ? 1.0f : -1.0f;
  const FeatureTrack t = compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  EXPECT_TRUE(t.values.allFinite());
  EXPECT_EQ(t.values.rows(), 30);
  // NaN or infinity is damaged audio, not sound: refused with the sample's index rather than turned into
  // ordinary-looking features.
  x[1000] = std::nanf("");
  try {
    compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
    FAIL() << "NaN samples were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("sample 1000 is NaN"), std::string::npos) << e.what();
  }
  x[1000] = 0;
  x[2001] = INFINITY;
  std::vector<float> stereo(2 * x.size());
  for (size_t i = 0; i < x.size(); ++i) stereo[2 * i] = stereo[2 * i + 1] = x[i];
  stereo[2 * 2001] = 0;  // the left channel is fine, the right one is not
  EXPECT_THROW(compute_features_samples(stereo.data(), x.size(), 2, 16000, FeatureConfig{}), InputError);
}

TEST(AudioDecode, InterleavedChannelsAreAveraged) {
  std::vector<float> stereo(2 * 1000);
  for (size_t i = 0; i < 1000; ++i) {
    stereo[2 * i] = 0.25f;
    stereo[2 * i + 1] = -0.75f;
  }
  auto s = memory_source(stereo.data(), 1000, 2, 16000, 16000);
  const std::vector<float> y = read_all(*s);
  ASSERT_EQ(y.size(), 1000u);
  for (float v : y) EXPECT_FLOAT_EQ(v, -0.25f);
}
