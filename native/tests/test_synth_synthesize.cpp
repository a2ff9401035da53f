// SPDX-License-Identifier: GPL-3.0-or-later
// Segment selection, length fitting, transitions and the fallback inside synthesize(): output length always equals
// the label track, same seed same output, transitions equal the paper's formula on the final output, the fallback
// on a 1-frame run and on an unreachable outlier, preference for close starts, no back-to-back repeats, and a
// GP-regression model whose transitions follow the learnt dynamics where a linear blend cuts across.
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "common/error.h"
#include "synth/resample.h"
#include "synth/synthesize.h"
#include "portable_random.h"
#include "synthetic_tables.h"

namespace coverbal::synth {
namespace {

// Each output frame belongs to exactly one piece, pieces are contiguous, each carries its frames' label, and every
// accepted transition on the final output equals interpolate_transition of the output's own known points.
void expect_consistent(const SynthesisResult& r, const std::vector<int>& labels, const LatentPredictor& f,
                       const LatentPredictor& g, const std::string& context) {
  ASSERT_EQ(r.latent.rows(), static_cast<Eigen::Index>(labels.size())) << context;
  ASSERT_TRUE(r.latent.allFinite()) << context;
  ASSERT_EQ(r.chosen_segments.size(), r.pieces.size()) << context;
  ASSERT_EQ(r.transitions.size() + (r.pieces.empty() ? 0 : 1), r.pieces.size()) << context;
  int next = 0;
  for (const SynthesisPiece& p : r.pieces) {
    ASSERT_EQ(p.output_start, next) << context;
    ASSERT_GE(p.output_length, 1) << context;
    for (int t = p.output_start; t < p.output_start + p.output_length; ++t)
      ASSERT_EQ(labels[static_cast<std::size_t>(t)], p.label) << context << " frame " << t;
    next += p.output_length;
  }
  ASSERT_EQ(next, static_cast<int>(labels.size())) << context;
  for (const TransitionRecord& tr : r.transitions) {
    if (tr.held_start) {
      EXPECT_EQ(tr.to_piece, 1) << context;
      EXPECT_TRUE(r.pieces[0].dropped) << context;
      EXPECT_EQ(r.chosen_segments[0], -1) << context;
      EXPECT_EQ(r.pieces[0].output_length, 1) << context;
      EXPECT_TRUE(r.latent.row(0) == r.latent.row(1)) << context;
      continue;
    }
    if (!tr.accepted) {
      EXPECT_TRUE(r.pieces[static_cast<std::size_t>(tr.to_piece)].dropped) << context;
      EXPECT_EQ(r.chosen_segments[static_cast<std::size_t>(tr.to_piece)], -1) << context;
      continue;
    }
    EXPECT_LE(tr.mean_square_step, r.transition_threshold) << context;
    const int s = tr.output_start, m = tr.length;
    const TransitionEnds e{r.latent.row(s).transpose(), r.latent.row(s + 1).transpose(),
                           r.latent.row(s + m - 2).transpose(), r.latent.row(s + m - 1).transpose()};
    const TransitionPath expected = interpolate_transition(e, m, f, g);
    EXPECT_LE((r.latent.middleRows(s, m) - expected.path).cwiseAbs().maxCoeff(), 1e-12)
        << context << " transition into piece " << tr.to_piece;
  }
}

TEST(SynthSynthesize, OutputLengthAlwaysEqualsLabelLength) {
  std::mt19937_64 rng(2024);
  const DampedPredictor f;
  for (int trial = 0; trial < 60; ++trial) {
    const int classes = 1 + trial % 3;
    const SegmentTable table = random_table(classes, 3, 3 + trial % 5, 45, static_cast<std::uint64_t>(trial));
    const int frames = 1 + static_cast<int>(rng() % 400);
    const std::vector<int> labels = random_labels(frames, classes, 1 + trial % 50, rng);
    SynthesisConfig config;
    config.seed = static_cast<std::uint64_t>(trial);
    const SynthesisResult r = synthesize(labels, table, f, f, config);
    expect_consistent(r, labels, f, f, "trial " + std::to_string(trial));
  }
}

TEST(SynthSynthesize, SameSeedSameOutputOtherSeedsVary) {
  const SegmentTable table = random_table(2, 6, 10, 40, 5);
  std::mt19937_64 rng(9);
  const std::vector<int> labels = random_labels(600, 2, 40, rng);
  const DampedPredictor f;
  SynthesisConfig config;
  config.seed = 42;
  const SynthesisResult a = synthesize(labels, table, f, f, config);
  const SynthesisResult b = synthesize(labels, table, f, f, config);
  EXPECT_TRUE(a.latent == b.latent) << "bitwise identical for the same seed";
  EXPECT_EQ(a.chosen_segments, b.chosen_segments);
  std::set<std::vector<int>> variants;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    config.seed = seed;
    variants.insert(synthesize(labels, table, f, f, config).chosen_segments);
  }
  EXPECT_GT(variants.size(), 1u) << "seeds give variations";
}

// Exact-fit runs (run length == segment length): the frames outside transition windows are the training latent.
TEST(SynthSynthesize, FramesOutsideTransitionsAreTheTrainingSegments) {
  std::mt19937_64 rng(1);
  std::vector<Eigen::VectorXd> rows;
  SegmentTable table;
  const int lengths[] = {30, 25};
  for (int l = 0; l < 2; ++l) {
    table.segments.push_back({l, 0, static_cast<int>(rows.size()), lengths[l]});
    Eigen::VectorXd c(3);
    c << 0.2 * l, 0, 0;
    append_smooth_segment(rows, c, lengths[l], rng);
  }
  table.latent = stack(rows);
  std::vector<int> labels;
  for (int k = 0; k < 4; ++k)
    for (int t = 0; t < lengths[k % 2]; ++t) labels.push_back(k % 2);
  const DampedPredictor f;
  SynthesisConfig config;
  config.repeat_penalty = 0;
  const SynthesisResult r = synthesize(labels, table, f, f, config);
  expect_consistent(r, labels, f, f, "exact fit");
  std::vector<bool> in_window(labels.size(), false);
  for (const TransitionRecord& tr : r.transitions) {
    ASSERT_TRUE(tr.accepted);
    for (int k = 2; k <= tr.length - 3; ++k) in_window[static_cast<std::size_t>(tr.output_start + k)] = true;
  }
  int untouched = 0;
  for (const SynthesisPiece& p : r.pieces) {
    EXPECT_EQ(p.source_length, p.output_length);
    for (int j = 0; j < p.output_length; ++j) {
      const int t = p.output_start + j;
      if (in_window[static_cast<std::size_t>(t)]) continue;
      ++untouched;
      EXPECT_TRUE(r.latent.row(t) == table.latent.row(p.source_start + j)) << "frame " << t;
    }
  }
  EXPECT_GT(untouched, 60);
}

// A 1-frame run cannot hold the two known points a transition needs: the piece is dropped, f runs alone, and
// the next piece is joined normally.
TEST(SynthSynthesize, FallbackOnOneFrameOutlierRun) {
  const SegmentTable table = random_table(2, 2, 30, 40, 3);
  std::vector<int> labels(30, 0);
  labels.push_back(1);
  labels.insert(labels.end(), 30, 0);
  const DampedPredictor f;
  const SynthesisResult r = synthesize(labels, table, f, f, SynthesisConfig{});
  expect_consistent(r, labels, f, f, "1-frame run");
  ASSERT_EQ(r.pieces.size(), 3u);
  EXPECT_TRUE(r.pieces[1].dropped);
  EXPECT_EQ(r.chosen_segments[1], -1);
  EXPECT_FALSE(r.transitions[0].accepted);
  EXPECT_EQ(r.transitions[0].tries, 0) << "no length fits into one frame";
  EXPECT_TRUE(r.transitions[1].accepted) << "the segment after the outlier is joined again";
  EXPECT_FALSE(r.pieces[2].dropped);
}

// A track that starts with a 1-frame run: the first frame holds the next piece's first frame; the next piece is
// kept (not frozen by f from a single frame) and placed from its segment's start.
TEST(SynthSynthesize, OneFrameFirstRunHoldsTheNextPiece) {
  const SegmentTable table = random_table(2, 2, 30, 40, 3);
  std::vector<int> labels{1};
  labels.insert(labels.end(), 30, 0);
  labels.insert(labels.end(), 30, 1);
  const DampedPredictor f;
  const SynthesisResult r = synthesize(labels, table, f, f, SynthesisConfig{});
  expect_consistent(r, labels, f, f, "1-frame first run");
  ASSERT_EQ(r.pieces.size(), 3u);
  EXPECT_TRUE(r.transitions[0].held_start);
  EXPECT_TRUE(r.pieces[0].dropped);
  EXPECT_FALSE(r.pieces[1].dropped);
  EXPECT_TRUE(r.latent.row(1) == table.latent.row(r.pieces[1].source_start));
  EXPECT_TRUE(r.latent.row(0) == r.latent.row(1));
  EXPECT_TRUE(r.transitions[1].accepted);
}

// A 40-frame label-0 segment near the origin and the only label-1 segment, 20 frames, far away at (50, -50).
SegmentTable near_and_far_table(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::VectorXd> rows;
  SegmentTable table;
  Eigen::VectorXd near(2), far(2);
  near << 0, 0;
  far << 50, -50;
  table.segments.push_back({0, 0, 0, 40});
  append_smooth_segment(rows, near, 40, rng);
  table.segments.push_back({1, 0, 40, 20});
  append_smooth_segment(rows, far, 20, rng);
  table.latent = stack(rows);
  return table;
}

// The only label-1 segment sits far away in latent space: no transition up to the limit keeps its steps like
// the training data's, so the piece is dropped and its frames come from f alone, starting where piece 0 ended.
TEST(SynthSynthesize, FallbackWhenNextSegmentIsUnreachable) {
  const SegmentTable table = near_and_far_table(4);
  std::vector<int> labels(30, 0);
  labels.insert(labels.end(), 20, 1);
  labels.insert(labels.end(), 30, 0);
  const DampedPredictor f;
  const SynthesisResult r = synthesize(labels, table, f, f, SynthesisConfig{});
  expect_consistent(r, labels, f, f, "unreachable");
  ASSERT_EQ(r.pieces.size(), 3u);
  EXPECT_TRUE(r.pieces[1].dropped);
  EXPECT_FALSE(r.transitions[0].accepted);
  EXPECT_EQ(r.transitions[0].tries, 13) << "every length 6, 8, ..., 30 was tried";
  EXPECT_EQ(r.transitions[0].length, 30);
  // M = 30: 26 generated frames; the 20-frame piece gives at most (20-2)/2 = 9, so 17 come from before the join.
  EXPECT_EQ(r.transitions[0].output_start, 30 - 17 - 2);
  EXPECT_TRUE(r.transitions[1].accepted);
  const Eigen::MatrixXd rolled = roll_forward(r.latent.row(28).transpose(), r.latent.row(29).transpose(), 6, f);
  EXPECT_LE((r.latent.middleRows(30, 6) - rolled).cwiseAbs().maxCoeff(), 1e-12) << "free-run from piece 0's end";
  EXPECT_LT(r.latent.middleRows(30, 20).rowwise().norm().maxCoeff(), 5.0) << "never jumps to the outlier";
}

// Lengths run out of room before the limit: a 12-frame piece gives at most 10 frames and the 20-frame piece 9, so
// M = 6 .. 22 are tried (9 tries) and M = 24 does not fit. The record describes M = 22: 18 generated frames, 9 on
// each side, path[0] at frame 12 - 9 - 2 = 1.
TEST(SynthSynthesize, FallbackRecordDescribesTheLastLengthThatFit) {
  const SegmentTable table = near_and_far_table(5);
  std::vector<int> labels(12, 0);
  labels.insert(labels.end(), 20, 1);
  labels.insert(labels.end(), 30, 0);
  const DampedPredictor f;
  const SynthesisResult r = synthesize(labels, table, f, f, SynthesisConfig{});
  expect_consistent(r, labels, f, f, "out of room");
  ASSERT_FALSE(r.transitions[0].accepted);
  EXPECT_EQ(r.transitions[0].tries, 9);
  EXPECT_EQ(r.transitions[0].length, 22);
  EXPECT_EQ(r.transitions[0].output_start, 1);
}

TEST(SynthSynthesize, PrefersCandidatesStartingNearThePreviousEnd) {
  std::mt19937_64 rng(8);
  std::vector<Eigen::VectorXd> rows;
  SegmentTable table;
  Eigen::VectorXd c0(2), c_far(2), c_near(2);
  c0 << 0, 0;
  c_far << 3, 3;
  append_smooth_segment(rows, c0, 30, rng);
  table.segments.push_back({0, 0, 0, 30});
  c_near = rows.back();
  table.segments.push_back({1, 0, 30, 30});
  append_smooth_segment(rows, c_far, 30, rng);
  table.segments.push_back({1, 0, 60, 30});
  append_smooth_segment(rows, c_near, 30, rng);
  table.latent = stack(rows);
  std::vector<int> labels(30, 0);
  labels.insert(labels.end(), 30, 1);
  const DampedPredictor f;
  SynthesisConfig config;
  config.variation = 0;
  EXPECT_EQ(synthesize(labels, table, f, f, config).pieces[1].segment, 2) << "the one starting near frame 29";
  config.distance_weight = 0;  // then only the (equal) length terms and table order decide
  EXPECT_EQ(synthesize(labels, table, f, f, config).pieces[1].segment, 1);
}

TEST(SynthSynthesize, LongRunsChainWithoutBackToBackRepeats) {
  const SegmentTable table = random_table(1, 3, 20, 20, 6);
  const std::vector<int> labels(200, 0);
  const DampedPredictor f;
  SynthesisConfig config;
  config.variation = 0;
  config.repeat_window = 1;
  const SynthesisResult r = synthesize(labels, table, f, f, config);
  expect_consistent(r, labels, f, f, "chain");
  ASSERT_GE(r.pieces.size(), 9u);
  for (std::size_t i = 1; i < r.pieces.size(); ++i)
    EXPECT_NE(r.pieces[i].segment, r.pieces[i - 1].segment) << "piece " << i;
}

TEST(SynthSynthesize, LengthFitTrimsLongAndWarpsNearFits) {
  const SegmentTable table = random_table(1, 1, 100, 100, 2);
  const DampedPredictor f;
  SynthesisConfig config;
  // 100-frame segment, 90-frame run: within 20 %, squeezed whole.
  SynthesisResult r = synthesize(std::vector<int>(90, 0), table, f, f, config);
  ASSERT_EQ(r.pieces.size(), 1u);
  EXPECT_EQ(r.pieces[0].source_length, 100);
  EXPECT_TRUE(r.latent.row(89) == table.latent.row(99));
  // 40-frame run: trimmed to its first 40 frames, unchanged.
  r = synthesize(std::vector<int>(40, 0), table, f, f, config);
  EXPECT_EQ(r.pieces[0].source_length, 40);
  EXPECT_TRUE(r.latent == table.latent.topRows(40));
  // 110-frame run: stretched.
  r = synthesize(std::vector<int>(110, 0), table, f, f, config);
  ASSERT_EQ(r.pieces.size(), 1u);
  EXPECT_EQ(r.pieces[0].output_length, 110);
}

TEST(SynthSynthesize, MisuseAndBadInput) {
  const SegmentTable table = random_table(2, 2, 10, 20, 1);
  const DampedPredictor f;
  EXPECT_THROW(synthesize({0, 0, 2, 2}, table, f, f), InputError);
  EXPECT_THROW(synthesize({0, -1}, table, f, f), InputError);
  SynthesisConfig bad;
  bad.transition_start_length = 4;
  EXPECT_THROW(synthesize({0, 0}, table, f, f, bad), std::invalid_argument);
  EXPECT_EQ(synthesize({}, table, f, f).latent.rows(), 0);
  const Progress cancel([](double, const std::string&) { return false; });
  EXPECT_THROW(synthesize(std::vector<int>(50, 0), table, f, f, SynthesisConfig{}, cancel), Cancelled);
}

// A linear decoder commutes with resampling: decode(resample(X)) = resample(decode(X)), and at coinciding frames
// (15 -> 60 fps, every 4th) the poses are the decoded source frames.
TEST(SynthSynthesize, DecodeResampledResamplesInLatentSpaceThenDecodes) {
  class LinearDecoder final : public PoseDecoder {
   public:
    Eigen::MatrixXd decode(const Eigen::MatrixXd& X) const override {
      Eigen::MatrixXd A(2, 3);
      A << 1, 2, 3, -1, 0, 0.5;
      return (X * A).rowwise() + Eigen::RowVector3d(10, 20, 30);
    }
  } decoder;
  const SegmentTable table = random_table(2, 2, 20, 30, 12);
  std::mt19937_64 rng(12);
  const std::vector<int> labels = random_labels(90, 2, 30, rng);
  const DampedPredictor f;
  const SynthesisResult r = synthesize(labels, table, f, f);
  const long n = resampled_frame_count(90, 15, 60);
  const Eigen::MatrixXd poses = decode_resampled(decoder, r.latent, 15, 60, n);
  ASSERT_EQ(poses.rows(), 360);
  ASSERT_EQ(poses.cols(), 3);
  const Eigen::MatrixXd direct = resample_latent(decoder.decode(r.latent), 15, 60, n);
  EXPECT_LE((poses - direct).cwiseAbs().maxCoeff(), 1e-9);
  const Eigen::MatrixXd at15 = decoder.decode(r.latent);
  for (int t = 0; t < 90; ++t) EXPECT_LE((poses.row(4 * t) - at15.row(t)).cwiseAbs().maxCoeff(), 1e-9);
}

// ---- a GP regression model of latent dynamics (the GP mean, as the GPDM's f and g) ------------------------

// f(a, b) = k([a b])^T (K + s^2 I)^{-1} Y with an RBF kernel on the concatenated pair, trained on triplets.
class GpMeanPredictor final : public LatentPredictor {
 public:
  GpMeanPredictor(const Eigen::MatrixXd& inputs /*[N][2Q]*/, const Eigen::MatrixXd& targets /*[N][Q]*/, double scale)
      : inputs_(inputs), scale_(scale) {
    const Eigen::Index n = inputs.rows();
    Eigen::MatrixXd k(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j) k(i, j) = kernel(inputs.row(i).transpose(), inputs.row(j).transpose());
    k.diagonal().array() += 1e-8;
    weights_ = k.llt().solve(targets);
  }
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override {
    Eigen::VectorXd z(a.size() + b.size());
    z << a, b;
    Eigen::VectorXd kz(inputs_.rows());
    for (Eigen::Index i = 0; i < inputs_.rows(); ++i) kz(i) = kernel(inputs_.row(i).transpose(), z);
    return weights_.transpose() * kz;
  }

 private:
  double kernel(const Eigen::VectorXd& x, const Eigen::VectorXd& y) const {
    return std::exp(-0.5 * (x - y).squaredNorm() / (scale_ * scale_));
  }
  Eigen::MatrixXd inputs_, weights_;
  double scale_;
};

// Unit-circle dynamics, 40 frames per turn. A transition from angle 0 to angle pi/2 over the natural number of
// frames follows the arc (radius ~1) under the GP model, where a linear blend of the same frames cuts the chord.
TEST(SynthSynthesize, GpTransitionFollowsLearntDynamics) {
  const double w = 2 * M_PI / 40;
  auto on_circle = [](double angle) {
    Eigen::VectorXd p(2);
    p << std::cos(angle), std::sin(angle);
    return p;
  };
  const int n = 80;  // two turns of triplets
  Eigen::MatrixXd fin(n, 4), fout(n, 2), bin(n, 4), bout(n, 2);
  for (int t = 0; t < n; ++t) {
    const double a0 = t * w;
    fin.row(t) << on_circle(a0).transpose(), on_circle(a0 + w).transpose();
    fout.row(t) = on_circle(a0 + 2 * w).transpose();
    bin.row(t) << on_circle(a0 + 2 * w).transpose(), on_circle(a0 + w).transpose();
    bout.row(t) = on_circle(a0).transpose();
  }
  const GpMeanPredictor f(fin, fout, 0.5), g(bin, bout, 0.5);
  const TransitionEnds e{on_circle(-w), on_circle(0), on_circle(M_PI / 2), on_circle(M_PI / 2 + w)};
  const int m = 13;  // path[1] -> path[M-2] spans 10 steps of w = pi/2
  const TransitionPath t = interpolate_transition(e, m, f, g);
  double worst_gp = 0, min_linear = 1;
  for (int k = 2; k <= m - 3; ++k) {
    worst_gp = std::max(worst_gp, std::abs(t.path.row(k).norm() - 1));
    const double s = (k - 1.0) / (m - 3.0);
    min_linear = std::min(min_linear, ((1 - s) * e.second + s * e.second_last).norm());
    EXPECT_NEAR(std::atan2(t.path(k, 1), t.path(k, 0)), (k - 1) * w, 0.02) << "on schedule at k=" << k;
  }
  EXPECT_LT(worst_gp, 0.01);
  EXPECT_LT(min_linear, 0.75);
}

}  // namespace
}  // namespace coverbal::synth

namespace coverbal::synth {
namespace {

// |x_{t+1} - x_{t-1}| / 2 per row: the speed of a latent path (a stand-in for the decoded wrist speed).
Eigen::VectorXd path_speed(const Eigen::MatrixXd& x) {
  const Eigen::Index n = x.rows();
  Eigen::VectorXd s(n);
  for (Eigen::Index t = 0; t < n; ++t) {
    const Eigen::Index a = std::max<Eigen::Index>(t - 1, 0), b = std::min<Eigen::Index>(t + 1, n - 1);
    s(t) = b > a ? (x.row(b) - x.row(a)).norm() / static_cast<double>(b - a) : 0.0;
  }
  return s;
}

double correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::ArrayXd x = a.array() - a.mean(), y = b.array() - b.mean();
  return (x * y).sum() / std::sqrt((x * x).sum() * (y * y).sum());
}

}  // namespace

TEST(SynthBeatTiming, RetimedPiecesFollowTheDriveAndKeepTheirSpans) {
  const SegmentTable table = random_table(2, 6, 20, 60, 11);
  std::mt19937_64 rng(3);
  const std::vector<int> labels = random_labels(900, 2, 120, rng);
  const DampedPredictor f;
  BeatTarget beat;
  beat.training_speed = Eigen::VectorXd::Zero(table.latent.rows());
  for (const MotionSegment& s : table.segments)  // speed inside each segment only, as training takes would give
    beat.training_speed.segment(s.start, s.length) = path_speed(table.latent.middleRows(s.start, s.length));
  beat.drive.resize(900);
  coverbal::testing::uniform_real_distribution<double> u01(0, 1);
  double level = -30;
  for (int t = 0; t < 900; ++t) {  // syllable-like loudness bursts every 3-6 frames
    if (u01(rng) < 0.25) level = -40 + 30 * u01(rng);
    beat.drive(t) = level;
  }
  SynthesisConfig plain;
  plain.seed = 4;
  SynthesisConfig timed = plain;
  timed.beat_timing = true;
  const SynthesisResult a = synthesize(labels, table, f, f, plain, {}, &beat);  // beat ignored when off
  const SynthesisResult b = synthesize(labels, table, f, f, timed, {}, &beat);
  expect_consistent(a, labels, f, f, "plain");
  expect_consistent(b, labels, f, f, "timed");
  EXPECT_EQ(a.chosen_segments, b.chosen_segments) << "re-timing happens after selection";
  int retimed = 0;
  for (const SynthesisPiece& p : b.pieces) {
    EXPECT_LE(p.beat_offset, timed.beat.max_offset_frames + 1e-12);
    retimed += p.beat_offset > 0;
  }
  EXPECT_GT(retimed, static_cast<int>(b.pieces.size()) / 2);
  // Inside the pieces (away from transitions) the output's speed follows the lagged drive better than before.
  Eigen::VectorXd lagged(900);
  for (int t = 0; t < 900; ++t) lagged(t) = beat.drive(std::max(t - timed.beat.lag_frames, 0));
  const double before = correlation(path_speed(a.latent), lagged), after = correlation(path_speed(b.latent), lagged);
  EXPECT_GT(after, before + 0.05) << "before " << before << " after " << after;
  std::printf("speed-drive correlation: %.3f plain, %.3f re-timed\n", before, after);
}

TEST(SynthBeatTiming, AFlatDriveChangesNothing) {
  const SegmentTable table = random_table(2, 4, 20, 50, 12);
  std::mt19937_64 rng(5);
  const std::vector<int> labels = random_labels(400, 2, 80, rng);
  const DampedPredictor f;
  BeatTarget beat{Eigen::VectorXd::Constant(400, -50.0), path_speed(table.latent)};
  SynthesisConfig timed;
  timed.beat_timing = true;
  EXPECT_TRUE(synthesize(labels, table, f, f, timed, {}, &beat).latent == synthesize(labels, table, f, f, {}).latent);
}

TEST(SynthBeatTiming, MissingOrMisSizedCurvesAreRejected) {
  const SegmentTable table = random_table(2, 3, 10, 20, 13);
  const std::vector<int> labels(50, 0);
  const DampedPredictor f;
  SynthesisConfig timed;
  timed.beat_timing = true;
  EXPECT_THROW(synthesize(labels, table, f, f, timed), std::invalid_argument);
  BeatTarget short_drive{Eigen::VectorXd::Zero(49), Eigen::VectorXd::Zero(table.latent.rows())};
  EXPECT_THROW(synthesize(labels, table, f, f, timed, {}, &short_drive), std::invalid_argument);
  BeatTarget short_speed{Eigen::VectorXd::Zero(50), Eigen::VectorXd::Zero(table.latent.rows() - 1)};
  EXPECT_THROW(synthesize(labels, table, f, f, timed, {}, &short_speed), std::invalid_argument);
  BeatTarget nan{Eigen::VectorXd::Constant(50, std::nan("")), Eigen::VectorXd::Zero(table.latent.rows())};
  EXPECT_THROW(synthesize(labels, table, f, f, timed, {}, &nan), std::invalid_argument);
}

}  // namespace coverbal::synth
