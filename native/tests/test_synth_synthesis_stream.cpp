// SPDX-License-Identifier: GPL-3.0-or-later
// Synthesis as a stream (synth/synthesis_stream.h): tracks sharing a prefix give the same poses there, played frames are
// the capture itself, one training row per frame inside one segment of the frame's label (or a constant slower step
// where a piece is stretched), every transition on the
// emitted output equals the paper's formula on its own known points and starts at the label change, generated poses
// are joined so that a residual the capture carries everywhere comes through exactly, the fallback is f's free run,
// and seeds, decodings and bad input behave.
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "synth/resample.h"
#include "synth/synthesis_stream.h"
#include "synth/transition.h"
#include "synthetic_tables.h"

namespace coverbal::synth {
namespace {

// A smooth nonlinear latent-to-pose map, [Q = 2] -> [D = 4].
class CurvedDecoder final : public PoseDecoder {
 public:
  Eigen::MatrixXd decode(const Eigen::MatrixXd& X) const override {
    Eigen::MatrixXd Y(X.rows(), 4);
    for (Eigen::Index t = 0; t < X.rows(); ++t)
      Y.row(t) << X(t, 0), X(t, 1), X(t, 0) * X(t, 1), std::sin(2 * X(t, 0));
    return Y;
  }
};

struct Streamed {
  Eigen::MatrixXd poses, latent, planned;
  Eigen::VectorXd source;
  SynthesisStreamCounts counts;
};

Streamed run(SynthesisStream& s, const std::vector<int>& labels) {
  const Eigen::Index T = static_cast<Eigen::Index>(labels.size());
  Streamed out;
  out.poses.resize(T, s.dimension());
  out.planned.resize(T, s.dimension());
  out.latent.resize(T, 2);
  out.source.resize(T);
  for (Eigen::Index t = 0; t < T; ++t) {
    out.poses.row(t) = s.push(labels[static_cast<std::size_t>(t)]).transpose();
    out.latent.row(t) = s.latent().transpose();
    out.source(t) = s.source();
    out.planned.row(t) = s.planned_pose().transpose();
  }
  out.counts = s.counts();
  return out;
}

// The capture: the decoder's poses of the training latent path plus `offset` (a residual the GP never explains).
Eigen::MatrixXd capture_of(const SegmentTable& table, const Eigen::RowVectorXd& offset) {
  Eigen::MatrixXd Y = CurvedDecoder().decode(table.latent);
  Y.rowwise() += offset;
  return Y;
}

int segment_of_row(const SegmentTable& table, int row) {
  for (std::size_t s = 0; s < table.segments.size(); ++s)
    if (row >= table.segments[s].start && row < table.segments[s].start + table.segments[s].length)
      return static_cast<int>(s);
  return -1;
}

// Label 0's segments (random_table(1, 3, 20, 30, 17)) and, after their rows, one label-1 segment per block of latent
// rows [n][2], in order.
SegmentTable label_zero_then(const std::vector<Eigen::MatrixXd>& label_one) {
  SegmentTable table = random_table(1, 3, 20, 30, 17);
  Eigen::Index rows = table.latent.rows();
  for (const Eigen::MatrixXd& block : label_one) rows += block.rows();
  Eigen::MatrixXd latent(rows, 2);
  Eigen::Index at = table.latent.rows();
  latent.topRows(at) = table.latent;
  for (const Eigen::MatrixXd& block : label_one) {
    latent.middleRows(at, block.rows()) = block;
    table.segments.push_back({1, 0, static_cast<int>(at), static_cast<int>(block.rows())});
    at += block.rows();
  }
  table.latent = latent;
  return table;
}

// n latent rows far from label 0's, at (x, y) drifting by `step` in x per row.
Eigen::MatrixXd far_block(int n, double x, double y, double step) {
  Eigen::MatrixXd block(n, 2);
  for (int k = 0; k < n; ++k) block.row(k) << x + step * k, y;
  return block;
}

// The table's own poses as a one-take capture (capture_of, no residual).
struct OneTakeCapture {
  explicit OneTakeCapture(const SegmentTable& table)
      : poses(capture_of(table, Eigen::RowVectorXd::Zero(4))), lengths{static_cast<int>(table.latent.rows())} {}
  OneTakeCapture(const OneTakeCapture&) = delete;
  OneTakeCapture& operator=(const OneTakeCapture&) = delete;
  Eigen::MatrixXd poses;
  std::vector<int> lengths;
  CaptureData data{&poses, &lengths};
};

// Segments chosen by their length alone: no distance cost, no variation, captured speed.
SynthesisConfig by_length_only() {
  SynthesisConfig config;
  config.distance_weight = 0;
  config.variation = 0;
  config.max_time_warp = 0;
  return config;
}

TEST(SynthSynthesisStream, PlayedFramesAreTheCaptureAndTransitionsFollowThePaper) {
  const DampedPredictor f;
  const CurvedDecoder decoder;
  long checked = 0, trials_without_fallback = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const int classes = 1 + trial % 3;
    const SegmentTable table = random_table(classes, 4, 8 + trial % 5, 45, static_cast<std::uint64_t>(trial));
    const Eigen::MatrixXd Y = capture_of(table, Eigen::RowVectorXd::Zero(4));
    const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
    const CaptureData capture{&Y, &lengths};
    std::mt19937_64 rng(100 + trial);
    const std::vector<int> labels = random_labels(500, classes, 1 + trial % 40, rng);
    SynthesisConfig config;
    config.seed = static_cast<std::uint64_t>(trial);
    config.max_time_warp = 0;  // pieces at captured speed (stretched pieces: PiecesStretchTowardsTheExpectedRun)
    SynthesisStream s(table, f, f, decoder, &capture, config);
    const Streamed r = run(s, labels);
    const std::string context = "trial " + std::to_string(trial);
    ASSERT_TRUE(r.poses.allFinite()) << context;
    long generated_runs = 0;
    for (Eigen::Index t = 0; t < r.source.size(); ++t) {
      const int label = labels[static_cast<std::size_t>(t)];
      if (std::isfinite(r.source(t))) {
        const int row = static_cast<int>(r.source(t));
        ASSERT_EQ(static_cast<double>(row), r.source(t)) << context;  // whole rows: nothing is time-warped
        EXPECT_TRUE(r.poses.row(t) == Y.row(row)) << context << " frame " << t;
        EXPECT_TRUE(r.latent.row(t) == table.latent.row(row)) << context << " frame " << t;
        const int seg = segment_of_row(table, row);
        EXPECT_EQ(table.segments[static_cast<std::size_t>(seg)].label, label) << context << " frame " << t;
        // Inside a piece the rows advance one per frame.
        if (t > 0 && std::isfinite(r.source(t - 1)) && labels[static_cast<std::size_t>(t - 1)] == label &&
            segment_of_row(table, static_cast<int>(r.source(t - 1))) == seg) {
          EXPECT_EQ(r.source(t - 1) + 1, r.source(t)) << context << " frame " << t;
        }
      } else if (t > 0 && std::isfinite(r.source(t - 1))) {
        ++generated_runs;
      }
      // A label change moves the pose at its own frame: it starts a transition (or the fallback).
      if (t > 0 && label != labels[static_cast<std::size_t>(t - 1)]) {
        EXPECT_FALSE(std::isfinite(r.source(t))) << context << " frame " << t;
      }
    }
    EXPECT_GT(generated_runs, 0) << context;
    // Every generated run that ends in played frames, with no label change inside it and no fallback in the stream,
    // is one paper transition between the two frames before it and the two after (the generated frames stand where
    // the segment's first rows would); with no residual in the capture its poses are the decoder's.
    for (Eigen::Index t = 2; t < r.source.size();) {
      if (std::isfinite(r.source(t))) {
        ++t;
        continue;
      }
      Eigen::Index end = t;
      while (end < r.source.size() && !std::isfinite(r.source(end))) ++end;
      bool one_label = true;
      for (Eigen::Index k = t + 1; k <= std::min<Eigen::Index>(end + 1, r.source.size() - 1); ++k)
        one_label = one_label && labels[static_cast<std::size_t>(k)] == labels[static_cast<std::size_t>(t)];
      EXPECT_LE((r.poses.middleRows(t, end - t) - decoder.decode(r.latent.middleRows(t, end - t))).cwiseAbs().maxCoeff(),
                1e-12) << context << " frames " << t << "-" << end;
      if (one_label && r.counts.fallbacks == 0 && end + 1 < r.source.size()) {
        const Eigen::Index g = end - t;
        EXPECT_LE(g, config.transition_max_length - 4) << context;
        const TransitionEnds e{r.latent.row(t - 2).transpose(), r.latent.row(t - 1).transpose(),
                               r.latent.row(end).transpose(), r.latent.row(end + 1).transpose()};
        const TransitionPath expected = interpolate_transition(e, static_cast<int>(g) + 4, f, f);
        EXPECT_LE((r.latent.middleRows(t, g) - expected.path.middleRows(2, g)).cwiseAbs().maxCoeff(), 1e-12)
            << context << " frames " << t << "-" << end;
        EXPECT_LE(expected.mean_square_step, s.transition_threshold()) << context;
        ++checked;
      }
      t = end;
    }
    if (r.counts.fallbacks == 0) ++trials_without_fallback;
    EXPECT_EQ(r.counts.frames, static_cast<long>(labels.size())) << context;
  }
  EXPECT_GE(trials_without_fallback, 12);
  EXPECT_GT(checked, 100);
}

TEST(SynthSynthesisStream, TracksThatAgreeUpToAFrameGiveTheSamePosesUpToIt) {
  // Determinism over a shared prefix: what the stream emitted for frames 0..t depends on labels 0..t only, so a
  // different future changes nothing sent (the stream never looks at a label before its push).
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(3, 5, 8, 40, 7);
  const Eigen::MatrixXd Y = capture_of(table, Eigen::RowVectorXd::Constant(4, 0.01));
  const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
  const CaptureData capture{&Y, &lengths};
  std::mt19937_64 rng(3);
  const std::vector<int> a = random_labels(400, 3, 30, rng);
  for (int cut : {1, 2, 37, 150, 399}) {
    std::vector<int> b(a.begin(), a.begin() + cut);
    std::mt19937_64 other(cut);
    const std::vector<int> tail = random_labels(400 - cut, 3, 30, other);
    b.insert(b.end(), tail.begin(), tail.end());
    SynthesisStream sa(table, f, f, decoder, &capture), sb(table, f, f, decoder, &capture);
    const Streamed ra = run(sa, a), rb = run(sb, b);
    EXPECT_TRUE(ra.poses.topRows(cut) == rb.poses.topRows(cut)) << "cut " << cut;
    EXPECT_TRUE(ra.latent.topRows(cut) == rb.latent.topRows(cut)) << "cut " << cut;
  }
}

TEST(SynthSynthesisStream, GeneratedPosesCarryTheCapturesResidualThrough) {
  // The capture is the decoder's poses plus a constant: join_generated_runs reproduces a straight line of residuals,
  // so every frame, generated or played, is the decoder's pose plus that constant.
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 6, 10, 40, 11);
  const Eigen::RowVectorXd offset = (Eigen::RowVectorXd(4) << 0.3, -0.2, 0.05, 0.1).finished();
  const Eigen::MatrixXd Y = capture_of(table, offset);
  const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
  const CaptureData capture{&Y, &lengths};
  std::mt19937_64 rng(5);
  const std::vector<int> labels = random_labels(600, 2, 35, rng);
  SynthesisConfig unstretched;  // a stretched piece's poses are the capture's spline, not the decoder's of its spline
  unstretched.max_time_warp = 0;
  SynthesisStream s(table, f, f, decoder, &capture, unstretched);
  const Streamed r = run(s, labels);
  Eigen::MatrixXd expected = decoder.decode(r.latent);
  expected.rowwise() += offset;
  EXPECT_LE((r.poses - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(r.counts.transitions, 5);
}

TEST(SynthSynthesisStream, GeneratedRunsBlendWithTheHermiteOfTheFramesAroundThem) {
  // With the capture's frame rate given, a transition's frames are join_generated_runs of its window at that rate: the
  // two frames emitted before it and the two captured rows after it known, the decoder's mean of the latent path
  // elsewhere, so the GP's shape is blended with the Hermite of those frames by the span (synth/pose_decoding.h). The
  // latent path and the rows played do not change with the rate; the transitions' poses do.
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 6, 10, 40, 11);
  const Eigen::MatrixXd Y = capture_of(table, Eigen::RowVectorXd::Constant(4, 0.02));
  const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
  std::vector<int> labels;
  for (int run = 0; run < 12; ++run) labels.insert(labels.end(), 45, run % 2);  // transitions end before a change
  const double fps = 15;
  const CaptureData without_rate{&Y, &lengths}, with_rate{&Y, &lengths, fps};
  // Every transition accepted: a fallback's free run is decoded before the piece after it is known (one-sided, so
  // never blended), which this check would otherwise have to tell apart.
  SynthesisConfig config;
  config.transition_threshold = 1e9;
  SynthesisStream plain(table, f, f, decoder, &without_rate, config),
      blended(table, f, f, decoder, &with_rate, config);
  const Streamed a = run(plain, labels), b = run(blended, labels);
  EXPECT_TRUE(a.latent == b.latent);
  const Eigen::Index T = b.poses.rows();
  int checked = 0;
  double moved = 0;
  for (Eigen::Index t = 2; t < T;) {
    if (std::isfinite(b.source(t))) {
      ++t;
      continue;
    }
    Eigen::Index end = t;
    while (end < T && !std::isfinite(b.source(end))) ++end;
    // A label change inside the run started a second plan from frames the first had generated: two windows.
    bool one_plan = true;
    for (Eigen::Index k = t + 1; k < end; ++k)
      one_plan = one_plan && labels[static_cast<std::size_t>(k)] == labels[static_cast<std::size_t>(k - 1)];
    if (one_plan && end + 2 <= T && std::isfinite(b.source(end + 1))) {
      const Eigen::Index W = end - t + 4;
      const Eigen::MatrixXd window = b.latent.middleRows(t - 2, W);
      Eigen::MatrixXd known_poses = b.poses.middleRows(t - 2, W);
      std::vector<bool> known(static_cast<std::size_t>(W), false);
      known[0] = known[1] = known[static_cast<std::size_t>(W - 2)] = known[static_cast<std::size_t>(W - 1)] = true;
      const Eigen::MatrixXd expected = join_generated_runs(decoder.decode(window), known_poses, known, fps);
      EXPECT_LT((b.poses.middleRows(t, end - t) - expected.middleRows(2, end - t)).cwiseAbs().maxCoeff(), 1e-9)
          << "frames " << t << ".." << end;
      moved = std::max(moved, (b.poses.middleRows(t, end - t) - a.poses.middleRows(t, end - t)).cwiseAbs().maxCoeff());
      ++checked;
    }
    t = end;
  }
  EXPECT_EQ(b.counts.fallbacks, 0);
  EXPECT_GE(checked, 5);
  EXPECT_GT(moved, 1e-3);  // the blend is on in the stream
}

TEST(SynthSynthesisStream, PiecesStretchTowardsTheExpectedRun) {
  // Segments shorter than the run a label is expected to go on for play slower, by at most 1 / (1 - max_time_warp),
  // never faster than captured: inside a piece the training row advances by one constant step in [1 - w, 1] per frame,
  // and a frame between two rows is the Catmull-Rom of its segment's captured poses (a row's own frame, the capture).
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 6, 6, 30, 17);  // short segments, long runs: pieces must stretch
  const Eigen::MatrixXd Y = capture_of(table, Eigen::RowVectorXd::Zero(4));
  const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
  const CaptureData capture{&Y, &lengths};
  std::mt19937_64 rng(21);
  const std::vector<int> labels = random_labels(800, 2, 80, rng);
  SynthesisConfig config;
  SynthesisStream s(table, f, f, decoder, &capture, config);
  const Streamed r = run(s, labels);
  const double w = config.max_time_warp;
  long stretched = 0, whole = 0;
  for (Eigen::Index t = 1; t < r.source.size(); ++t) {
    if (!std::isfinite(r.source(t))) continue;
    const int seg = segment_of_row(table, static_cast<int>(std::floor(r.source(t))));
    const MotionSegment& m = table.segments[static_cast<std::size_t>(seg)];
    const double u = r.source(t) - m.start;
    const Eigen::RowVectorXd expected = catmull_rom_at(Y.middleRows(m.start, m.length), u).transpose();
    ASSERT_LE((r.poses.row(t) - expected).cwiseAbs().maxCoeff(), 1e-12) << "frame " << t;
    if (u == std::floor(u)) {
      EXPECT_TRUE(r.poses.row(t) == Y.row(static_cast<Eigen::Index>(r.source(t)))) << "frame " << t;
    }
    if (std::isfinite(r.source(t - 1)) && labels[static_cast<std::size_t>(t)] == labels[static_cast<std::size_t>(t - 1)] &&
        segment_of_row(table, static_cast<int>(std::floor(r.source(t - 1)))) == seg && r.source(t) > r.source(t - 1)) {
      const double step = r.source(t) - r.source(t - 1);
      EXPECT_LE(step, 1 + 1e-12) << "frame " << t;
      EXPECT_GE(step, 1 - w - 1e-12) << "frame " << t;
      (step < 1 - 1e-9 ? stretched : whole) += 1;
    }
  }
  // 16 steps (43 when written, before a rejected join tried the next cheapest segment, often a longer one that needs
  // no stretch; 0 with stretching off).
  EXPECT_GT(stretched, 10);
  // max_time_warp 0: every piece at captured speed.
  SynthesisConfig still = config;
  still.max_time_warp = 0;
  SynthesisStream plain(table, f, f, decoder, &capture, still);
  const Streamed p = run(plain, labels);
  for (Eigen::Index t = 0; t < p.source.size(); ++t)
    if (std::isfinite(p.source(t))) {
      ASSERT_EQ(p.source(t), std::floor(p.source(t))) << "frame " << t;
    }
}

TEST(SynthSynthesisStream, TheNextPlannedPoseIsTheNextPoseUnlessTheLabelChanges) {
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 5, 8, 30, 13);
  const Eigen::MatrixXd Y = capture_of(table, Eigen::RowVectorXd::Zero(4));
  const std::vector<int> lengths{static_cast<int>(table.latent.rows())};
  const CaptureData capture{&Y, &lengths};
  std::mt19937_64 rng(8);
  const std::vector<int> labels = random_labels(500, 2, 60, rng);
  SynthesisStream s(table, f, f, decoder, &capture);
  const Streamed r = run(s, labels);
  long changed = 0;
  for (std::size_t t = 0; t + 1 < labels.size(); ++t) {
    if (labels[t + 1] != labels[t]) {
      ++changed;
      continue;
    }
    EXPECT_TRUE(r.planned.row(static_cast<Eigen::Index>(t)) == r.poses.row(static_cast<Eigen::Index>(t + 1))) << t;
  }
  EXPECT_GT(changed, 5);
  EXPECT_GT(r.counts.pieces, changed);  // chains too
}

TEST(SynthSynthesisStream, FallbackIsTheFreeRunOfF) {
  // Label 1's only segment is far from everything: no transition into it is short enough, so f runs alone.
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = label_zero_then({far_block(20, 50, 50, 0.01)});
  const OneTakeCapture capture(table);
  std::vector<int> labels(15, 0);
  labels.resize(30, 1);
  SynthesisStream s(table, f, f, decoder, &capture.data);
  const Streamed r = run(s, labels);
  EXPECT_EQ(r.counts.fallbacks, 1);
  const Eigen::MatrixXd expected = roll_forward(r.latent.row(13).transpose(), r.latent.row(14).transpose(), 15, f);
  EXPECT_LE((r.latent.middleRows(15, 15) - expected).cwiseAbs().maxCoeff(), 1e-12);
  for (int t = 15; t < 30; ++t) EXPECT_FALSE(std::isfinite(r.source(t))) << t;
}

TEST(SynthSynthesisStream, ARejectedJoinTriesTheNextCheapestSegmentBeforeTheFallback) {
  // Label 1 has two segments: one far from everything, the cheapest by length (40 frames against an expected 30;
  // no distance cost, no variation), and one near the label-0 motion. No transition into the far one is accepted,
  // so the stream joins the near one instead of running f alone.
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const Eigen::MatrixXd label_zero_start = random_table(1, 3, 20, 30, 17).latent.topRows(20);
  SegmentTable table = label_zero_then({far_block(40, 50, 50, 0.01),
                                        label_zero_start.array() + 0.01});  // label 0's first frames, nudged
  const int far = table.segments[table.segments.size() - 2].start, near = table.segments.back().start;
  const OneTakeCapture capture(table);
  std::vector<int> labels(15, 0);
  labels.resize(35, 1);
  const SynthesisConfig config = by_length_only();
  SynthesisStream s(table, f, f, decoder, &capture.data, config);
  const Streamed r = run(s, labels);
  EXPECT_EQ(r.counts.fallbacks, 0);
  EXPECT_GE(r.counts.transitions, 1);
  int played = 0;
  for (int t = 15; t < 35; ++t) {
    if (!std::isfinite(r.source(t))) continue;
    EXPECT_GE(r.source(t), near) << t;  // never the far segment
    ++played;
  }
  EXPECT_GT(played, 5);
  // Every join accepted: the far segment, the cheapest, is the one played (it was tried first).
  SynthesisConfig accept_all = config;
  accept_all.transition_threshold = 1e9;
  SynthesisStream lenient(table, f, f, decoder, &capture.data, accept_all);
  const Streamed l = run(lenient, labels);
  int played_far = 0;
  for (int t = 15; t < 35; ++t) played_far += std::isfinite(l.source(t)) && l.source(t) >= far && l.source(t) < near;
  EXPECT_GT(played_far, 5);
  // The far segment alone (the near one taken out) gives the fallback.
  table.segments.pop_back();
  SynthesisStream alone(table, f, f, decoder, &capture.data, config);
  EXPECT_EQ(run(alone, labels).counts.fallbacks, 1);
}

TEST(SynthSynthesisStream, WhenEveryCandidateIsRejectedTheFreeRunLastsTheCheapestPiece) {
  // Label 1's two segments are both far away: 40 frames (the cheapest against an expected 30) and 20. Both joins
  // are rejected, so f runs alone over the cheapest's 40 frames: one free run for a 40-frame label run (20 frames
  // would have needed two).
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = label_zero_then({far_block(40, 50, 50, 0.01), far_block(20, -50, -50, -0.01)});
  const OneTakeCapture capture(table);
  std::vector<int> labels(15, 0);
  labels.resize(55, 1);
  const CountingPredictor counted_f(f), counted_g(f);
  SynthesisStream s(table, counted_f, counted_g, decoder, &capture.data, by_length_only());
  const Streamed r = run(s, labels);
  EXPECT_EQ(r.counts.fallbacks, 1);
  // At frame 15 one forward run from the emitted frames serves both candidates' every length and the fallback: its
  // 40 frames are that plan's forward predictions (a run per length and candidate would make 182 + 90 + 40); backward
  // runs start at each length's own right ends (13 lengths for the 40 frames, 9 for the 20: 182 + 90). When the free
  // run ends (the last frame) the next piece is planned the same way, from other emitted frames: 26 + 272 more.
  EXPECT_EQ(counted_f.calls, 40 + 26);
  EXPECT_EQ(counted_g.calls, 2 * (182 + 90));
  const Eigen::MatrixXd expected = roll_forward(r.latent.row(13).transpose(), r.latent.row(14).transpose(), 40, f);
  EXPECT_LE((r.latent.middleRows(15, 40) - expected).cwiseAbs().maxCoeff(), 1e-12);
  for (int t = 15; t < 55; ++t) EXPECT_FALSE(std::isfinite(r.source(t))) << t;
}

TEST(SynthSynthesisStream, SeedsVaryAndGpMeanDecodesEveryFrame) {
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 8, 10, 40, 19);
  std::mt19937_64 rng(21);
  const std::vector<int> labels = random_labels(400, 2, 30, rng);
  SynthesisConfig c0, c1;
  c1.seed = 1;
  SynthesisStream a(table, f, f, decoder, nullptr, c0), b(table, f, f, decoder, nullptr, c0),
      c(table, f, f, decoder, nullptr, c1);
  const Streamed ra = run(a, labels), rb = run(b, labels), rc = run(c, labels);
  EXPECT_TRUE(ra.poses == rb.poses);
  EXPECT_FALSE(ra.poses == rc.poses);
  EXPECT_LE((ra.poses - decoder.decode(ra.latent)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SynthSynthesisStream, MisuseAndBadInput) {
  const DampedPredictor f;
  const CurvedDecoder decoder;
  const SegmentTable table = random_table(2, 2, 8, 20, 23);
  SynthesisConfig beat;
  beat.beat_timing = true;
  EXPECT_THROW(SynthesisStream(table, f, f, decoder, nullptr, beat), std::invalid_argument);
  EXPECT_THROW(SynthesisStream(SegmentTable{}, f, f, decoder, nullptr), std::invalid_argument);
  const Eigen::MatrixXd wrong = Eigen::MatrixXd::Zero(3, 4);
  const std::vector<int> lengths{3};
  const CaptureData capture{&wrong, &lengths};
  EXPECT_THROW(SynthesisStream(table, f, f, decoder, &capture), std::invalid_argument);
  SynthesisStream s(table, f, f, decoder, nullptr);
  s.push(0);
  try {
    s.push(2);
    FAIL() << "label 2 has no segment";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 1"), std::string::npos) << e.what();
  }
  s.push(1);  // the stream goes on after a refused label
  EXPECT_EQ(s.frames(), 2);
}

}  // namespace
}  // namespace coverbal::synth
