// SPDX-License-Identifier: GPL-3.0-or-later
// The streaming features (audio/feature_stream.h) against the offline ones (audio/features.h):
//   - the oracle: lags covering the recording, levels and calibration given as the offline run found them, rows
//     bit for bit equal to compute_features for any push size, on real speech (the bundled jfk.flac) and a
//     synthetic voice;
//   - the causal stream (running levels and calibration, default lags) close to offline, measured on jfk.flac;
//   - latency: each row leaves as soon as lookahead_samples() past its last pooled frame have arrived, never
//     later;
//   - bad samples, bad settings, a second utterance.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "audio/decode.h"
#include "audio/feature_stream.h"
#include "audio/features.h"
#include "common/error.h"
#include "synthetic_takes.h"
#include "test_support.h"

using coverbal::InputError;
using coverbal::audio::FeatureConfig;
using coverbal::audio::FeatureRow;
using coverbal::audio::FeatureStream;
using coverbal::audio::FeatureStreamConfig;
using coverbal::audio::FeatureTrack;

namespace {

std::vector<float> jfk_samples() {
  const std::string path = coverbal::testing::source_dir() + "/assets/speech/jfk.flac";
  auto source = coverbal::audio::open_file_source(path, 16000);
  return coverbal::audio::read_all(*source);
}

std::vector<FeatureRow> run_stream(const std::vector<float>& x, const FeatureConfig& c, const FeatureStreamConfig& s,
                                   size_t chunk) {
  FeatureStream stream(c, s);
  std::vector<FeatureRow> rows;
  for (size_t i = 0; i < x.size(); i += chunk) stream.push(x.data() + i, std::min(chunk, x.size() - i), rows);
  stream.finish(rows);
  return rows;
}

// A stream that sees the whole recording before it decides anything, given what the offline run computed from
// all of it: the silence reference and activity levels (learned by a first stream over the same samples) and the
// tenseness calibration.
std::vector<FeatureRow> oracle_stream(const std::vector<float>& x, const FeatureTrack& offline, size_t chunk) {
  FeatureStreamConfig covering;
  covering.pitch_lag = covering.activity_lag = static_cast<long>(x.size() / 160 + 10);
  covering.level_window_s = covering.calibration_window_s = static_cast<double>(x.size()) / 16000 + 10;
  FeatureStream learn(FeatureConfig{}, covering);
  std::vector<FeatureRow> ignored;
  learn.push(x.data(), x.size(), ignored);
  learn.finish(ignored);
  covering.levels = learn.levels();  // of every frame of the recording, as offline
  FeatureConfig given;
  given.use_given_calibration = true;
  given.calibration = offline.calibration;
  return run_stream(x, given, covering, chunk);
}

void expect_rows_equal(const std::vector<FeatureRow>& rows, const FeatureTrack& t) {
  ASSERT_EQ(static_cast<long>(rows.size()), t.values.rows());
  long value_diffs = 0, flag_diffs = 0;
  for (long k = 0; k < t.values.rows(); ++k) {
    const FeatureRow& r = rows[static_cast<size_t>(k)];
    ASSERT_EQ(r.frame, k);
    for (int d = 0; d < FeatureTrack::kDims; ++d) value_diffs += r.values[static_cast<size_t>(d)] != t.values(k, d);
    flag_diffs += r.speaking != (t.speaking[static_cast<size_t>(k)] != 0);
    flag_diffs += r.voiced != (t.voiced[static_cast<size_t>(k)] != 0);
    value_diffs += r.f0_hz != t.f0_hz(k);
    value_diffs += r.loudness_db != t.loudness_db(k);
  }
  EXPECT_EQ(value_diffs, 0);
  EXPECT_EQ(flag_diffs, 0);
}

}  // namespace

TEST(AudioFeatureStream, OracleEqualsOfflineOnRealSpeechForAnyPushSize) {
  const std::vector<float> x = jfk_samples();
  const FeatureTrack offline = coverbal::audio::compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  ASSERT_GT(offline.calibration.frames, 0);  // the per-utterance calibration, not the fallback
  for (size_t chunk : {size_t{1}, size_t{37}, size_t{160}, size_t{4096}, x.size()}) {
    SCOPED_TRACE("push size " + std::to_string(chunk));
    expect_rows_equal(oracle_stream(x, offline, chunk), offline);
  }
}

bool same_rows(const std::vector<FeatureRow>& a, const std::vector<FeatureRow>& b) {
  if (a.size() != b.size()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (a[k].frame != b[k].frame || a[k].values != b[k].values || a[k].speaking != b[k].speaking ||
        a[k].voiced != b[k].voiced || a[k].f0_hz != b[k].f0_hz || a[k].loudness_db != b[k].loudness_db)
      return false;
  return true;
}

TEST(AudioFeatureStream, CausalRowsDoNotDependOnThePushSize) {
  // Each decision sees the frames its lag allows and no more, so a microphone's 10 ms buffers, a file's 4096-sample
  // blocks and one push of everything give the same rows (running levels and calibration included).
  const std::vector<float> x = jfk_samples();
  const std::vector<FeatureRow> reference = run_stream(x, FeatureConfig{}, FeatureStreamConfig{}, 160);
  for (size_t chunk : {size_t{1}, size_t{333}, size_t{4096}, x.size()})
    EXPECT_TRUE(same_rows(run_stream(x, FeatureConfig{}, FeatureStreamConfig{}, chunk), reference)) << "push size " << chunk;
  // No lags, a short energy slope and long glottal windows: the glottal analysis, which waits for samples, not
  // frames, is what holds decisions back, so a large push would let them see further ahead if nothing capped it.
  FeatureStreamConfig quick;
  quick.pitch_lag = 0;
  quick.activity_lag = 0;
  FeatureConfig slow_glottal;
  slow_glottal.slope_half_frames = 1;
  slow_glottal.glottal.periods = 20;
  EXPECT_TRUE(same_rows(run_stream(x, slow_glottal, quick, 7), run_stream(x, slow_glottal, quick, x.size())));
}

TEST(AudioFeatureStream, OracleEqualsOfflineOnASyntheticVoiceWithPauses) {
  const std::vector<float> x = coverbal::testing::synthetic_speech(10.0, 16000, 7);
  const FeatureTrack offline = coverbal::audio::compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  expect_rows_equal(oracle_stream(x, offline, 512), offline);
}

namespace {

struct Agreement {
  double speaking = 0, voiced = 0, f0_within_1pc = 0;
};

// The causal stream with the default settings (pitch lag 50 ms, activity lag 150 ms, pauses held 0.3 s; levels
// and calibration learned as the speech arrives) against the offline features of the same samples.
Agreement causal_agreement(const std::vector<float>& x, const char* name) {
  const FeatureTrack offline = coverbal::audio::compute_features_samples(x.data(), x.size(), 1, 16000, FeatureConfig{});
  const std::vector<FeatureRow> rows = run_stream(x, FeatureConfig{}, FeatureStreamConfig{}, 320);
  EXPECT_EQ(static_cast<long>(rows.size()), offline.values.rows());
  double speaking = 0, voiced = 0, both_voiced = 0, f0_close = 0, extra = 0, missed = 0;
  for (long k = 0; k < offline.values.rows() && k < static_cast<long>(rows.size()); ++k) {
    const FeatureRow& r = rows[static_cast<size_t>(k)];
    const bool o = offline.speaking[static_cast<size_t>(k)] != 0;
    speaking += r.speaking == o;
    extra += r.speaking && !o;
    missed += !r.speaking && o;
    voiced += r.voiced == (offline.voiced[static_cast<size_t>(k)] != 0);
    if (r.f0_hz > 0 && offline.f0_hz(k) > 0) {
      both_voiced += 1;
      f0_close += std::abs(r.f0_hz / offline.f0_hz(k) - 1) < 0.01;
    }
  }
  const double T = static_cast<double>(offline.values.rows());
  std::printf("causal stream vs offline on %s: speaking %.4f (%g extra, %g missed of %g frames), voiced %.4f, "
              "f0 within 1%% %.4f\n", name, speaking / T, extra, missed, T, voiced / T, f0_close / both_voiced);
  return {speaking / T, voiced / T, f0_close / both_voiced};
}

}  // namespace

TEST(AudioFeatureStream, CausalStreamIsCloseToOfflineOnRealSpeech) {
  // Measured when written: speaking 0.891 of the frames agree (10 frames extra at pause ends, 8 missed in
  // pauses the offline run fills), voiced 0.988, f0 within 1 % on 0.989 of the frames voiced in both. The bounds
  // leave room for a small change of the rules, not for a different result.
  const Agreement a = causal_agreement(jfk_samples(), "jfk.flac");
  EXPECT_GE(a.speaking, 0.87);
  EXPECT_GE(a.voiced, 0.975);
  EXPECT_GE(a.f0_within_1pc, 0.975);
}

TEST(AudioFeatureStream, CausalStreamIsCloseToOfflineOnTheTrainingTakes) {
  // The pause hold (0.3 s) was chosen on these two takes' speaking agreement (0 to 0.7 s tried, activity lags
  // 100 to 250 ms): 0.972 and 0.976 at the default lags when written.
  COVERBAL_REQUIRE_SHARED(path001, "zeggs/001_Neutral_0.wav");
  COVERBAL_REQUIRE_SHARED(path003, "zeggs/003_Neutral_2.wav");
  for (const std::string& path : {path001, path003}) {
    auto source = coverbal::audio::open_file_source(path, 16000);
    const Agreement a = causal_agreement(coverbal::audio::read_all(*source), path.c_str());
    EXPECT_GE(a.speaking, 0.96) << path;
    EXPECT_GE(a.voiced, 0.98) << path;
  }
}

TEST(AudioFeatureStream, EachRowLeavesAsSoonAsItsLookaheadArrived) {
  const std::vector<float> x = coverbal::testing::synthetic_speech(10.0, 16000, 3);
  for (long pitch_lag : {0L, 5L}) {
    for (long activity_lag : {0L, 15L, 40L}) {
      FeatureStreamConfig s;
      s.pitch_lag = pitch_lag;
      s.activity_lag = activity_lag;
      const FeatureConfig c;
      FeatureStream stream(c, s);
      const long lookahead = stream.lookahead_samples();
      std::vector<FeatureRow> rows;
      // One sample at a time: the row count after each push says exactly when each row left.
      for (size_t i = 0; i < x.size(); ++i) {
        const size_t before = rows.size();
        stream.push(x.data() + i, 1, rows);
        for (size_t r = before; r < rows.size(); ++r) {
          // The last analysis frame row k pools, and the sample count its lookahead asks for.
          const double tk = static_cast<double>(rows[r].frame) / c.fps;
          const long j_last = static_cast<long>(std::ceil((tk + 0.5 / c.fps) / c.hop_s - 1e-9)) - 1;
          const long hop = std::lround(c.hop_s * c.analysis_rate);
          const long needed = j_last * hop + lookahead;
          const long arrived = static_cast<long>(i) + 1;
          // Exactly then: not later (the latency holds), not earlier (the latency is not overstated). The
          // synthetic voice's f0 (110-170 Hz) keeps its glottal windows shorter than the lookahead.
          ASSERT_EQ(arrived, needed) << "row " << rows[r].frame << " (lags " << pitch_lag << ", " << activity_lag << ")";
        }
      }
      stream.finish(rows);
      EXPECT_EQ(static_cast<long>(rows.size()), coverbal::audio::motion_frame_count(10.0, c.fps));
      for (size_t r = 0; r < rows.size(); ++r) ASSERT_EQ(rows[r].frame, static_cast<long>(r));
    }
  }
}

TEST(AudioFeatureStream, ASecondUtteranceStartsAtZeroAndKeepsTheLevels) {
  const std::vector<float> x = coverbal::testing::synthetic_speech(10.0, 16000, 5);
  FeatureStream stream(FeatureConfig{}, FeatureStreamConfig{});
  std::vector<FeatureRow> first, second;
  stream.push(x.data(), x.size(), first);
  stream.finish(first);
  const auto levels = stream.levels();
  EXPECT_TRUE(levels.energy_given);
  EXPECT_GT(levels.peak_abs, 0.0);
  stream.push(x.data(), x.size(), second);
  stream.finish(second);
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(second.front().frame, 0);
  long speaking_first = 0, speaking_second = 0;
  for (size_t k = 0; k < first.size(); ++k) {
    speaking_first += first[k].speaking;
    speaking_second += second[k].speaking;
  }
  EXPECT_GT(speaking_first, 0);
  // The second utterance starts with the levels the first one ended with: the same speech is found again.
  EXPECT_LE(std::abs(speaking_second - speaking_first), static_cast<long>(first.size()) / 33);
}

TEST(AudioFeatureStream, BadSamplesAndSettingsAreRefused) {
  FeatureStream stream(FeatureConfig{}, FeatureStreamConfig{});
  std::vector<FeatureRow> rows;
  std::vector<float> x(400, 0.1f);
  x[123] = std::nanf("");
  try {
    stream.push(x.data(), x.size(), rows, "microphone");
    FAIL() << "a NaN sample was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("microphone"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sample 123"), std::string::npos) << e.what();
  }
  FeatureStreamConfig s;
  s.pitch_lag = -1;
  EXPECT_THROW(FeatureStream(FeatureConfig{}, s), std::invalid_argument);
  s = FeatureStreamConfig{};
  s.activity_lag = 2000000;
  EXPECT_THROW(FeatureStream(FeatureConfig{}, s), std::invalid_argument);
  s = FeatureStreamConfig{};
  s.level_window_s = 0;
  EXPECT_THROW(FeatureStream(FeatureConfig{}, s), std::invalid_argument);
  FeatureConfig c;
  c.fps = 0;
  EXPECT_THROW(FeatureStream(c, FeatureStreamConfig{}), std::invalid_argument);
}
