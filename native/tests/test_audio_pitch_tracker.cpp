// SPDX-License-Identifier: GPL-3.0-or-later
// The fixed-lag pitch tracker (audio/pitch.h PitchTracker), and track_pitch built on it, against the
// whole-recording Viterbi as it was written before the tracker (reference_track_pitch below, verbatim):
// the same path when the lag covers the recording, each frame's f0 the offline path of the frames seen so far,
// agreement on a synthetic voice with pauses and noise, reuse, bad arguments.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "audio/pitch.h"
#include "portable_random.h"

using coverbal::audio::kMaxPitchCandidates;
using coverbal::audio::PitchAnalyzer;
using coverbal::audio::PitchConfig;
using coverbal::audio::PitchFrame;
using coverbal::audio::PitchTracker;
using coverbal::audio::track_pitch;

namespace {

constexpr double kHop = 0.01;

// Frames with random candidates: 0..6 candidates between 60 and 500 Hz, strengths in [-0.2, 1], peaks.
std::vector<PitchFrame> random_frames(int T, std::mt19937& rng) {
  coverbal::testing::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<PitchFrame> frames(static_cast<size_t>(T));
  for (auto& f : frames) {
    f.count = static_cast<uint8_t>(std::min(kMaxPitchCandidates, static_cast<int>(u(rng) * (kMaxPitchCandidates + 1))));
    for (int i = 0; i < f.count; ++i) {
      f.freq[i] = static_cast<float>(60.0 * std::pow(500.0 / 60.0, u(rng)));
      f.strength[i] = static_cast<float>(-0.2 + 1.2 * u(rng));
    }
    f.local_peak = static_cast<float>(u(rng));
  }
  return frames;
}

// The whole-recording path finder as it was before PitchTracker (kept verbatim as an independent reference).
std::vector<float> reference_track_pitch(const std::vector<PitchFrame>& frames, double global_peak, const PitchConfig& config,
                               double hop_s) {
  const size_t T = frames.size();
  std::vector<float> f0(T, 0.0f);
  if (T == 0) return f0;
  constexpr int S = coverbal::audio::kMaxPitchCandidates + 1;  // state 0 = unvoiced, s >= 1 = candidate s-1
  const double time_correction = 0.01 / hop_s;
  const double vuc = config.voiced_unvoiced_cost * time_correction;
  const double ojc = config.octave_jump_cost * time_correction;
  const double vt = config.voicing_threshold;
  auto local_strength = [&](const PitchFrame& fr, int s) -> double {
    if (s == 0) {
      const double ratio = global_peak > 0 ? fr.local_peak / global_peak : 0.0;
      return vt + std::max(0.0, 2.0 - ratio / (config.silence_threshold / (1.0 + vt)));
    }
    return fr.strength[s - 1];
  };
  // score_t(s) = local(t, s) + max_{s'} [score_{t-1}(s') - cost(s', s)]; back[t][s] = argmax.
  std::vector<uint8_t> back(T * S, 0);
  double prev[S], cur[S];
  for (int s = 0; s < S; ++s)
    prev[s] = s <= frames[0].count ? local_strength(frames[0], s) : -std::numeric_limits<double>::infinity();
  for (size_t t = 1; t < T; ++t) {
    const PitchFrame& a = frames[t - 1];
    const PitchFrame& b = frames[t];
    for (int s = 0; s < S; ++s) {
      if (s > b.count) {
        cur[s] = -std::numeric_limits<double>::infinity();
        continue;
      }
      double best = -std::numeric_limits<double>::infinity();
      int arg = 0;
      for (int p = 0; p <= a.count; ++p) {
        double cost;
        if (p == 0 && s == 0) cost = 0;
        else if (p == 0 || s == 0) cost = vuc;
        else cost = ojc * std::abs(std::log2(static_cast<double>(a.freq[p - 1]) / b.freq[s - 1]));
        const double v = prev[p] - cost;
        if (v > best) {
          best = v;
          arg = p;
        }
      }
      cur[s] = best + local_strength(b, s);
      back[t * S + static_cast<size_t>(s)] = static_cast<uint8_t>(arg);
    }
    std::copy(cur, cur + S, prev);
  }
  int s = 0;
  for (int i = 1; i < S; ++i)
    if (prev[i] > prev[s]) s = i;
  for (size_t t = T; t-- > 0;) {
    f0[t] = s == 0 ? 0.0f : frames[t].freq[s - 1];
    s = back[t * S + static_cast<size_t>(s)];
  }
  return f0;
}

std::vector<float> stream(PitchTracker& tracker, const std::vector<PitchFrame>& frames, double peak) {
  std::vector<float> out;
  for (size_t t = 0; t < frames.size(); ++t) {
    float f0 = -1;
    if (tracker.push(frames[t], peak, &f0)) out.push_back(f0);
    else EXPECT_LT(static_cast<long>(t), tracker.lag());
  }
  tracker.finish(out);
  return out;
}

// A voice: a glide 110 -> 220 Hz with a little vibrato, pauses of silence and of noise between its phrases.
std::vector<float> synthetic_voice(double rate, std::mt19937& rng) {
  coverbal::testing::normal_distribution<double> noise(0.0, 1.0);
  std::vector<float> x;
  double phase = 0;
  for (int phrase = 0; phrase < 4; ++phrase) {
    const int voiced = static_cast<int>(rate * (0.6 + 0.2 * phrase));
    for (int i = 0; i < voiced; ++i) {
      const double u = static_cast<double>(i) / voiced;
      const double f = 110.0 * std::pow(2.0, u) * (1 + 0.02 * std::sin(2 * M_PI * 5 * i / rate));
      phase += 2 * M_PI * f / rate;
      double s = 0;
      for (int h = 1; h <= 8; ++h) s += std::sin(h * phase) / h;
      x.push_back(static_cast<float>(0.3 * s + 0.003 * noise(rng)));
    }
    const int pause = static_cast<int>(rate * 0.3);
    for (int i = 0; i < pause; ++i) x.push_back(static_cast<float>((phrase % 2 ? 0.02 : 0.0005) * noise(rng)));
  }
  return x;
}

}  // namespace

TEST(PitchTracker, ALagCoveringTheRecordingIsTrackPitch) {
  std::mt19937 rng(21);
  const PitchConfig config;
  for (int T : {1, 2, 5, 200}) {
    const auto frames = random_frames(T, rng);
    const std::vector<float> offline = reference_track_pitch(frames, 0.8, config, kHop);
    EXPECT_EQ(track_pitch(frames, 0.8, config, kHop), offline) << "T " << T;
    for (long lag : {static_cast<long>(T), static_cast<long>(T) + 3}) {
      PitchTracker tracker(config, kHop, lag);
      EXPECT_EQ(stream(tracker, frames, 0.8), offline) << "T " << T << " lag " << lag;
    }
  }
}

TEST(PitchTracker, EachFrameIsTheOfflinePathOfTheFramesSeenSoFar) {
  std::mt19937 rng(22);
  const PitchConfig config;
  const auto frames = random_frames(80, rng);
  const std::vector<float> whole = reference_track_pitch(frames, 0.8, config, kHop);
  for (long lag : {0L, 1L, 3L, 10L}) {
    PitchTracker tracker(config, kHop, lag);
    const std::vector<float> got = stream(tracker, frames, 0.8);
    ASSERT_EQ(got.size(), frames.size());
    for (size_t t = 0; t + static_cast<size_t>(lag) < frames.size(); ++t) {
      const std::vector<PitchFrame> seen(frames.begin(), frames.begin() + static_cast<long>(t) + lag + 1);
      EXPECT_EQ(got[t], reference_track_pitch(seen, 0.8, config, kHop)[t]) << "lag " << lag << " t " << t;
    }
    for (size_t t = frames.size() - static_cast<size_t>(lag); t < frames.size(); ++t) EXPECT_EQ(got[t], whole[t]);
  }
}

TEST(PitchTracker, ASyntheticVoiceIsTrackedAlmostAsOfflineWithATenthOfASecond) {
  const double rate = 16000;
  std::mt19937 rng(23);
  const std::vector<float> x = synthetic_voice(rate, rng);
  const PitchConfig config;
  PitchAnalyzer analyzer(config, rate);
  const int hop = static_cast<int>(rate * kHop), L = analyzer.segment_length();
  std::vector<PitchFrame> frames;
  std::vector<float> padded(static_cast<size_t>(L), 0.0f);
  padded.insert(padded.end(), x.begin(), x.end());
  padded.insert(padded.end(), static_cast<size_t>(L), 0.0f);
  double peak = 0;
  for (float v : x) peak = std::max(peak, static_cast<double>(std::fabs(v)));
  for (size_t c = static_cast<size_t>(L); c + static_cast<size_t>(L / 2) < padded.size() - static_cast<size_t>(L / 2);
       c += static_cast<size_t>(hop)) {
    PitchFrame f;
    analyzer.analyze(padded.data() + c - static_cast<size_t>(L / 2), f);
    frames.push_back(f);
  }
  const std::vector<float> offline = reference_track_pitch(frames, peak, config, kHop);
  ASSERT_EQ(track_pitch(frames, peak, config, kHop), offline);
  long voiced = 0;
  for (float f : offline) voiced += f > 0;
  ASSERT_GT(voiced, static_cast<long>(frames.size()) / 2);  // the glides are found
  std::vector<double> agreement;
  for (long lag : {0L, 10L}) {
    PitchTracker tracker(config, kHop, lag);
    const std::vector<float> got = stream(tracker, frames, peak);
    long same = 0;
    for (size_t t = 0; t < got.size(); ++t) same += got[t] == offline[t];
    agreement.push_back(static_cast<double>(same) / static_cast<double>(got.size()));
  }
  EXPECT_GE(agreement[1], 0.995) << agreement[0];
  EXPECT_GE(agreement[1], agreement[0]);
}

TEST(PitchTracker, ReusedAfterFinishAndRefusesBadArguments) {
  std::mt19937 rng(24);
  const PitchConfig config;
  const auto a = random_frames(50, rng), b = random_frames(20, rng);
  PitchTracker tracker(config, kHop, 5);
  const std::vector<float> first = stream(tracker, a, 0.5);
  float f0 = 0;
  for (const auto& f : b) tracker.push(f, 0.5, &f0);
  tracker.reset();
  EXPECT_EQ(stream(tracker, a, 0.5), first);
  EXPECT_THROW(PitchTracker(config, kHop, -1), std::invalid_argument);
  EXPECT_THROW(PitchTracker(config, 0.0, 2), std::invalid_argument);
}
