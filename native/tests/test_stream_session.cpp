// SPDX-License-Identifier: GPL-3.0-or-later
// The live session (stream/session.h) with the bundled demo model on the bundled jfk.flac:
//   - it is its stages composed: the LabelStream's labels through SynthesisStream and SplineStream;
//   - its poses do not depend on how the samples are cut into pushes;
//   - onset: speech after a stretch of room noise changes the poses, and visibly, within the second and a half after
//     it; no pose (that one included) leaves later than latency_seconds() after its own time, and some leave that
//     late, for both presets, with the samples pushed 1 ms at a time;
//   - the default preset keeps poses at 30 fps within 400 ms, the low one within 250 ms;
//   - input at another rate goes through the converter (and its hold counts in the latency); flush() ends an
//     utterance and the next one's frames follow on; bad input is refused without ending the session.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "audio/decode.h"
#include "common/error.h"
#include "model/coverbal_model.h"
#include "model/gpdm_adapters.h"
#include "model/generation.h"
#include "model/stream_labels.h"
#include "stream/session.h"
#include "synth/spline_stream.h"
#include "synth/synthesis_stream.h"
#include "portable_random.h"
#include "demo_data.h"
#include "test_support.h"

using coverbal::model::CoverbalModel;
using coverbal::testing::demo;
using coverbal::testing::jfk;
using coverbal::stream::Session;
using coverbal::stream::SessionOptions;
using coverbal::stream::SessionPoses;

namespace {

SessionPoses run(const std::vector<float>& x, double rate, std::size_t chunk, const SessionOptions& o = {}) {
  Session s(demo(), o);
  SessionPoses out;
  for (std::size_t i = 0; i < x.size(); i += chunk) s.push(x.data() + i, std::min(chunk, x.size() - i), rate, out);
  s.flush(out);
  return out;
}

std::vector<float> room_noise(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  coverbal::testing::normal_distribution<double> normal;
  std::vector<float> x(n);
  for (float& v : x) v = static_cast<float>(3e-4 * normal(rng));
  return x;
}

TEST(StreamSession, IsItsStagesComposed) {
  const double rate = demo().features.analysis_rate;
  const std::vector<float> x = jfk(rate);
  const SessionPoses got = run(x, rate, 160);
  // The stages by hand.
  coverbal::model::LabelStream labels(demo(), SessionOptions{}.labels);
  std::vector<coverbal::model::StreamedLabel> decided;
  for (std::size_t i = 0; i < x.size(); i += 160) labels.push(x.data() + i, std::min<std::size_t>(160, x.size() - i), decided);
  labels.finish(decided);
  const coverbal::model::GpdmPredictor f(demo().forward), b(demo().backward);
  const coverbal::model::GpdmDecoder decoder(demo().gpdm);
  const coverbal::synth::CaptureData capture = coverbal::model::capture_data(demo());
  coverbal::synth::SynthesisStream synthesis(demo().segments, f, b, decoder, &capture);
  coverbal::synth::SplineStream spline(synthesis.dimension(), demo().fps, 30);
  std::vector<double> poses;
  for (const auto& l : decided) {
    const Eigen::VectorXd pose = synthesis.push(l.label);  // before planned_pose(): it plans the frame after
    spline.push(pose, synthesis.planned_pose(), poses);
  }
  ASSERT_EQ(got.poses.size(), poses.size());
  EXPECT_TRUE(got.poses == poses);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(spline.frames_out()));
  for (std::size_t j = 0; j < got.size(); ++j) ASSERT_EQ(got.frames[j], static_cast<long>(j));
  // About the offline frame count of the file at 30 fps (the stream stops at its last model frame).
  const double duration = static_cast<double>(x.size()) / rate;
  EXPECT_NEAR(static_cast<double>(got.size()), duration * 30, 3);
  EXPECT_GT(synthesis.counts().transitions, 3);
}

TEST(StreamSession, PosesDoNotDependOnThePushSize) {
  const double rate = demo().features.analysis_rate;
  const std::vector<float> x = jfk(rate);
  const SessionPoses reference = run(x, rate, x.size());
  for (std::size_t chunk : {1UL, 37UL, 160UL, 4096UL}) {
    const SessionPoses got = run(x, rate, chunk);
    EXPECT_TRUE(got.poses == reference.poses) << chunk;
    EXPECT_TRUE(got.labels == reference.labels) << chunk;
    EXPECT_TRUE(got.frames == reference.frames) << chunk;
  }
}

TEST(StreamSession, SpeechAfterNoiseMovesThePosesWithinTheLatency) {
  const double rate = demo().features.analysis_rate;
  const std::vector<float> speech = jfk(rate);
  // The excerpt starts where jfk.flac first gets loud: its first 10 ms with a tenth of the loudest 10 ms' RMS.
  const std::size_t hop = static_cast<std::size_t>(rate / 100);
  std::vector<double> rms;
  for (std::size_t i = 0; i + hop <= speech.size(); i += hop) {
    double e = 0;
    for (std::size_t k = i; k < i + hop; ++k) e += static_cast<double>(speech[k]) * speech[k];
    rms.push_back(std::sqrt(e / static_cast<double>(hop)));
  }
  const double loudest = *std::max_element(rms.begin(), rms.end());
  const std::size_t first = static_cast<std::size_t>(
      std::find_if(rms.begin(), rms.end(), [&](double r) { return r > 0.1 * loudest; }) - rms.begin());
  const double lead_s = 3;
  const std::size_t lead = static_cast<std::size_t>(lead_s * rate), tail = static_cast<std::size_t>(4 * rate);
  std::vector<float> with = room_noise(lead + tail, 1), without = with;
  for (std::size_t k = 0; k < tail; ++k) with[lead + k] += speech[first * hop + k];
  for (const char* preset : {"default", "low"}) {
    SessionOptions o;
    o.labels = coverbal::model::stream_preset(preset);
    const std::size_t chunk = 16;  // 1 ms: the resolution of the measurement
    const SessionPoses a = run(with, rate, chunk, o), b = run(without, rate, chunk, o);
    ASSERT_EQ(a.size(), b.size());
    const double latency = Session(demo(), o).latency_seconds();
    const long D = static_cast<long>(a.poses.size() / a.size());
    std::size_t diverge = a.size();
    double moved = 0;
    for (std::size_t j = 0; j < a.size(); ++j) {
      double d = 0;
      for (long c = 0; c < D; ++c)
        d = std::max(d, std::abs(a.poses[j * static_cast<std::size_t>(D) + static_cast<std::size_t>(c)] -
                                 b.poses[j * static_cast<std::size_t>(D) + static_cast<std::size_t>(c)]));
      if (d > 0 && diverge == a.size()) diverge = j;
      if (a.decided_s[j] <= lead_s + 1.5) moved = std::max(moved, d);
    }
    ASSERT_LT(diverge, a.size()) << preset << ": the speech never changed the poses";
    // The first changed pose left after the speech began arriving and no later than the latency after its own time;
    // no pose left later than that, and some as late (within an analysis step and a push: the bound is not loose).
    EXPECT_GT(a.decided_s[diverge], lead_s) << preset;
    double slowest = 0;
    for (std::size_t j = 0; j < a.size(); ++j) slowest = std::max(slowest, a.decided_s[j] - a.frames[j] / o.fps);
    EXPECT_LE(a.decided_s[diverge] - a.frames[diverge] / o.fps, latency + 1e-9) << preset;
    EXPECT_LE(slowest, latency + 1e-9) << preset;
    EXPECT_GE(slowest, latency - 0.010 - 0.001) << preset;
    // Within a second of it the pose is visibly elsewhere (0.1 rad in some joint).
    EXPECT_GT(moved, 0.1) << preset;
    std::printf("%s: latency %.3f s; speech at %.3f s changed the pose of %.3f s at %.3f s; slowest pose %.3f s; "
                "largest change %.2f rad\n", preset, latency, lead_s, a.frames[diverge] / o.fps, a.decided_s[diverge],
                slowest, moved);
  }
}

TEST(StreamSession, PresetsKeepTheirBudgetsAt30Fps) {
  SessionOptions o;
  EXPECT_LE(Session(demo(), o).latency_seconds(), 0.400);
  o.labels = coverbal::model::stream_preset("low");
  EXPECT_LE(Session(demo(), o).latency_seconds(), 0.250);
  // The wait of the output spline is in it: half a model frame at 30 fps.
  EXPECT_NEAR(Session(demo(), o).latency_seconds() - Session(demo(), o).label_latency_seconds(), 0.5 / demo().fps, 1e-9);
  // At other input rates the converter holds a few samples more (6 ms at 8 kHz): still inside the budgets.
  for (const double rate : {8000.0, 11025.0, 22050.0, 44100.0, 48000.0, 96000.0}) {
    for (const char* preset : {"default", "low"}) {
      o.labels = coverbal::model::stream_preset(preset);
      Session s(demo(), o);
      const double at_analysis_rate = s.latency_seconds();
      const std::vector<float> x = room_noise(static_cast<std::size_t>(rate), 2);
      SessionPoses out;
      for (std::size_t i = 0; i < x.size(); i += 256) s.push(x.data() + i, std::min<std::size_t>(256, x.size() - i), rate, out);
      EXPECT_GT(s.latency_seconds(), at_analysis_rate) << preset << " at " << rate;
      EXPECT_LE(s.latency_seconds(), std::string(preset) == "low" ? 0.250 : 0.400) << preset << " at " << rate;
    }
  }
}

TEST(StreamSession, OtherRatesFlushAndBadInput) {
  const std::vector<float> x = jfk(48000);
  Session s(demo(), SessionOptions{});
  SessionPoses first, second;
  const double label_latency = s.latency_seconds();
  for (std::size_t i = 0; i < x.size(); i += 480) s.push(x.data() + i, std::min<std::size_t>(480, x.size() - i), 48000, first);
  EXPECT_GT(s.latency_seconds(), label_latency);            // the converter's hold counts
  EXPECT_LT(s.latency_seconds(), label_latency + 0.01);
  EXPECT_THROW(s.push(x.data(), 10, 44100, first), std::invalid_argument);  // one rate per utterance
  const float bad[2] = {0.1f, std::nanf("")};
  EXPECT_THROW(s.push(bad, 2, 48000, first), coverbal::InputError);
  s.flush(first);
  const double duration = static_cast<double>(x.size()) / 48000;
  EXPECT_NEAR(static_cast<double>(first.size()), duration * 30, 3);
  // The next utterance, at the analysis rate, follows on.
  const std::vector<float> y = jfk(demo().features.analysis_rate);
  s.push(y.data(), y.size() / 2, demo().features.analysis_rate, second);
  s.flush(second);
  ASSERT_GT(second.size(), 0U);
  EXPECT_EQ(second.frames.front(), first.frames.back() + 1);
  for (std::size_t j = 1; j < second.size(); ++j) ASSERT_EQ(second.frames[j], second.frames[j - 1] + 1);
}

TEST(StreamSession, BadOptions) {
  SessionOptions o;
  o.fps = 0;
  EXPECT_THROW(Session(demo(), o), std::invalid_argument);
  o = SessionOptions{};
  o.synthesis.beat_timing = true;
  EXPECT_THROW(Session(demo(), o), std::invalid_argument);
  CoverbalModel motion_only = demo();
  motion_only.has_speech_model = false;
  EXPECT_THROW(Session(motion_only, SessionOptions{}), std::invalid_argument);
  // A label the speech model gives but no training segment has: refused at the start, not at its first frame.
  CoverbalModel no_gesture = demo();
  auto& segs = no_gesture.segments.segments;
  segs.erase(std::remove_if(segs.begin(), segs.end(), [](const auto& s) { return s.label == 1; }), segs.end());
  EXPECT_THROW(Session(no_gesture, SessionOptions{}), std::invalid_argument);
}

TEST(StreamSession, AModelWithoutTrainingPosesDecodesByTheGpMeanAndSaysSo) {
  CoverbalModel old = demo();
  old.training_poses.resize(0, 0);
  Session s(old, SessionOptions{});
  EXPECT_EQ(s.decoding(), coverbal::synth::Decoding::kGpMean);
  ASSERT_EQ(s.warnings().size(), 1U);
  EXPECT_NE(s.warnings()[0].find("GP mean"), std::string::npos);
  const std::vector<float> x = jfk(demo().features.analysis_rate);
  SessionPoses out;
  s.push(x.data(), x.size() / 4, demo().features.analysis_rate, out);
  s.flush(out);
  EXPECT_GT(out.size(), 50U);
}

}  // namespace
