// SPDX-License-Identifier: GPL-3.0-or-later
// synth/pose_decoding.h and SynthesisResult::source: every frame synthesize() copies from a segment names the
// training row its latent point is the spline of (checked against the spline itself); `capture` decoding plays
// the captured poses there (exactly at whole rows, inside the take at its ends), joins generated runs to them with
// continuous position and velocity and a bounded correction, and removes a decoder's frame-to-frame tremor that
// `gp-mean` decoding keeps; the decodings' names round-trip; bad inputs are refused.
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "portable_random.h"
#include "synth/pose_decoding.h"
#include "synth/resample.h"
#include "synth/synthesize.h"

namespace coverbal::synth {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Two takes of smooth random latent paths (Q = 2), segments of 8-20 rows with alternating labels.
struct Fixture {
  SegmentTable table;
  std::vector<int> take_lengths;
};

Fixture smooth_table(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  coverbal::testing::normal_distribution<double> normal;
  coverbal::testing::uniform_int_distribution<int> len(8, 20);
  Fixture f;
  std::vector<Eigen::Vector2d> rows;
  for (int take = 0; take < 2; ++take) {
    const int start = static_cast<int>(rows.size());
    Eigen::Vector2d x(0.3 * take, 0), v(0, 0);
    for (int s = 0; s < 8; ++s) {
      const int n = len(rng);
      f.table.segments.push_back({s % 2, take, static_cast<int>(rows.size()), n});
      for (int t = 0; t < n; ++t) {
        v = 0.8 * v + 0.05 * Eigen::Vector2d(normal(rng), normal(rng));
        x += v;
        rows.push_back(x);
      }
    }
    f.take_lengths.push_back(static_cast<int>(rows.size()) - start);
  }
  f.table.latent.resize(static_cast<Eigen::Index>(rows.size()), 2);
  for (std::size_t i = 0; i < rows.size(); ++i) f.table.latent.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  return f;
}

std::vector<int> labels_with_runs(const std::vector<int>& runs) {
  std::vector<int> labels;
  int label = 0;
  for (int n : runs) {
    labels.insert(labels.end(), static_cast<std::size_t>(n), label);
    label = 1 - label;
  }
  return labels;
}

class DampedPredictor final : public LatentPredictor {
 public:
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override { return b + 0.8 * (b - a); }
};

// A linear decoder with an optional tremor: mean(x) = A x + amplitude * sin(freq * (x0 + 2 x1)) per dimension,
// i.e. a reconstruction error that changes quickly along the latent path, as the GP mean's does.
class LinearDecoder final : public PoseDecoder {
 public:
  LinearDecoder(Eigen::MatrixXd A, double amplitude, double freq) : A_(std::move(A)), amplitude_(amplitude), freq_(freq) {}
  Eigen::MatrixXd decode(const Eigen::MatrixXd& X) const override {
    Eigen::MatrixXd Y = X * A_.transpose();
    for (Eigen::Index t = 0; t < Y.rows(); ++t)
      for (Eigen::Index d = 0; d < Y.cols(); ++d)
        Y(t, d) += amplitude_ * std::sin(freq_ * (X(t, 0) + 2 * X(t, 1)) + static_cast<double>(d));
    return Y;
  }
  const Eigen::MatrixXd& A() const { return A_; }

 private:
  Eigen::MatrixXd A_;
  double amplitude_, freq_;
};

Eigen::MatrixXd mixing() {
  Eigen::MatrixXd A(3, 2);
  A << 1.0, 0.2, -0.4, 0.9, 0.5, 0.5;
  return A;
}

double mean_jerk(const Eigen::MatrixXd& P) {
  double sum = 0;
  for (Eigen::Index t = 3; t < P.rows(); ++t)
    sum += (P.row(t) - 3 * P.row(t - 1) + 3 * P.row(t - 2) - P.row(t - 3)).norm();
  return sum / static_cast<double>(P.rows() - 3);
}

TEST(SynthesisSource, CopiedFramesNameTheTrainingRowTheirLatentPointIsTheSplineOf) {
  const Fixture f = smooth_table(3);
  const DampedPredictor p;
  SynthesisConfig config;
  config.variation = 0.5;
  for (std::uint64_t seed = 0; seed < 6; ++seed) {
    config.seed = seed;
    const std::vector<int> labels = labels_with_runs({17, 9, 30, 4, 12, 25, 1, 14, 40, 8});
    const SynthesisResult r = synthesize(labels, f.table, p, p, config);
    ASSERT_EQ(r.source.size(), static_cast<Eigen::Index>(labels.size()));
    int captured = 0;
    for (const SynthesisPiece& piece : r.pieces) {
      if (piece.dropped) continue;
      const Eigen::MatrixXd clip = f.table.latent.middleRows(piece.source_start, piece.source_length);
      for (int t = piece.output_start; t < piece.output_start + piece.output_length; ++t) {
        const double s = r.source(t);
        if (!std::isfinite(s)) continue;
        ++captured;
        ASSERT_GE(s, piece.source_start - 1e-9);
        ASSERT_LE(s, piece.source_start + piece.source_length - 1 + 1e-9);
        const Eigen::VectorXd expect = catmull_rom_at(clip, s - piece.source_start);
        EXPECT_LT((r.latent.row(t).transpose() - expect).norm(), 1e-9) << "seed " << seed << " frame " << t;
      }
    }
    // Every generated frame is a transition's or the fallback's: accepted transitions' generated rows are NaN.
    for (const TransitionRecord& tr : r.transitions) {
      if (!tr.accepted) continue;
      for (int k = 2; k <= tr.length - 3; ++k) EXPECT_TRUE(std::isnan(r.source(tr.output_start + k))) << seed;
    }
    EXPECT_GT(captured, static_cast<int>(labels.size()) / 2) << seed;
  }
}

TEST(SynthesisSource, BeatTimingKeepsTheSourceInsideThePieceAndMonotone) {
  const Fixture f = smooth_table(5);
  const DampedPredictor p;
  SynthesisConfig config;
  config.beat_timing = true;
  const std::vector<int> labels = labels_with_runs({20, 15, 33, 18, 26});
  BeatTarget beat;
  beat.drive.resize(static_cast<Eigen::Index>(labels.size()));
  for (Eigen::Index t = 0; t < beat.drive.size(); ++t) beat.drive(t) = 60 + 10 * std::sin(0.7 * static_cast<double>(t));
  beat.training_speed.resize(f.table.latent.rows());
  for (Eigen::Index i = 0; i < beat.training_speed.size(); ++i)
    beat.training_speed(i) = 0.5 + 0.4 * std::sin(0.5 * static_cast<double>(i));
  const SynthesisResult r = synthesize(labels, f.table, p, p, config, {}, &beat);
  bool warped = false;
  for (const SynthesisPiece& piece : r.pieces) {
    if (piece.dropped) continue;
    warped = warped || piece.beat_offset > 0.1;
    double last = -1;
    for (int t = piece.output_start; t < piece.output_start + piece.output_length; ++t) {
      const double s = r.source(t);
      if (!std::isfinite(s)) continue;
      EXPECT_GE(s, piece.source_start - 1e-9);
      EXPECT_LE(s, piece.source_start + piece.source_length - 1 + 1e-9);
      EXPECT_GE(s, last - 1e-9) << "frame " << t;
      last = s;
    }
  }
  EXPECT_TRUE(warped);  // the drive and speed differ enough for beat timing to move something
}

TEST(CaptureDecoding, PlaysTheCapturedPosesAtTheirRowsAndInsideTheTake) {
  const Fixture f = smooth_table(7);
  const LinearDecoder decoder(mixing(), 0.0, 1.0);
  // Captured poses: the decoder's poses plus a per-row offset, so captured frames differ from the GP mean.
  Eigen::MatrixXd Y = decoder.decode(f.table.latent);
  for (Eigen::Index i = 0; i < Y.rows(); ++i) Y.row(i).array() += 0.01 * static_cast<double>(i % 7);
  const CaptureData capture{&Y, &f.take_lengths};
  SynthesisResult r;
  const int first_take = f.take_lengths[0];
  // Whole rows, a fraction, the last row of take 0 and a fraction just past it (stays on take 0's spline, clamped).
  const std::vector<double> source = {0, 3, 3.5, static_cast<double>(first_take - 1), first_take - 0.5,
                                      static_cast<double>(first_take), first_take + 0.25};
  r.source = Eigen::Map<const Eigen::VectorXd>(source.data(), static_cast<Eigen::Index>(source.size()));
  r.latent.resize(r.source.size(), 2);
  for (Eigen::Index t = 0; t < r.source.size(); ++t) r.latent.row(t) = f.table.latent.row(static_cast<Eigen::Index>(r.source(t)));
  const Eigen::MatrixXd P = capture_poses(decoder, r, capture);
  EXPECT_EQ((P.row(0) - Y.row(0)).norm(), 0.0);
  EXPECT_EQ((P.row(1) - Y.row(3)).norm(), 0.0);
  EXPECT_LT((P.row(2).transpose() - catmull_rom_at(Y.topRows(first_take), 3.5)).norm(), 1e-12);
  EXPECT_EQ((P.row(3) - Y.row(first_take - 1)).norm(), 0.0);
  EXPECT_LT((P.row(4).transpose() - catmull_rom_at(Y.topRows(first_take), first_take - 0.5)).norm(), 1e-12);
  EXPECT_EQ((P.row(5) - Y.row(first_take)).norm(), 0.0);  // the second take starts at its own first row
  const Eigen::MatrixXd second = Y.bottomRows(Y.rows() - first_take);
  EXPECT_LT((P.row(6).transpose() - catmull_rom_at(second, 0.25)).norm(), 1e-12);
}

TEST(CaptureDecoding, GeneratedRunsJoinWithContinuousPositionAndVelocity) {
  // Captured frames 0..9 and 40..49 on a straight line of poses; the decoder's mean is far off and flat in between,
  // so the correction carries everything: both ends must continue the line's position and velocity.
  const int T = 50;
  Eigen::MatrixXd Y(T, 3);
  for (int i = 0; i < T; ++i) Y.row(i) = Eigen::RowVector3d(0.02 * i, -0.01 * i, 0.5);
  const std::vector<int> takes = {T};
  const CaptureData capture{&Y, &takes};
  const LinearDecoder decoder(Eigen::MatrixXd::Zero(3, 2), 0.0, 1.0);  // mean = 0 everywhere
  SynthesisResult r;
  r.latent = Eigen::MatrixXd::Zero(T, 2);
  r.source = Eigen::VectorXd::Constant(T, kNaN);
  for (int t = 0; t < 10; ++t) r.source(t) = t;
  for (int t = 40; t < T; ++t) r.source(t) = t;
  // A straight line of residuals is reproduced exactly.
  EXPECT_LT((capture_poses(decoder, r, capture) - Y).cwiseAbs().maxCoeff(), 1e-12);
  // Now the two captured stretches move differently from the blend between them (a bend on each side): the
  // one-frame velocity on either side of each join still equals the captured side's, to within 3/d^2 of the
  // difference (d = 31 here), and positions have no step.
  for (int t = 40; t < T; ++t) Y.row(t) = Eigen::RowVector3d(0.9 - 0.03 * (t - 40), 0.1 + 0.005 * (t - 40), 0.4);
  const Eigen::MatrixXd P = capture_poses(decoder, r, capture);
  const Eigen::RowVector3d v_left(0.02, -0.01, 0), v_right(-0.03, 0.005, 0);
  const Eigen::RowVector3d m = (Y.row(40) - Y.row(9)) / 31.0;
  const double tolerance = 3.0 / (31.0 * 31.0) * 2 * ((v_left - m).norm() + (v_right - m).norm());
  EXPECT_LT((P.row(10) - P.row(9) - v_left).norm(), tolerance);
  EXPECT_LT((P.row(40) - P.row(39) - v_right).norm(), tolerance);
  for (int t = 10; t <= 40; ++t) EXPECT_LT((P.row(t) - P.row(t - 1)).norm(), 0.1) << t;
  // Without the velocity terms (the residual's plain linear blend) the joins kink.
  EXPECT_GT((m - v_left).norm(), 10 * tolerance);
}

TEST(CaptureDecoding, TheVelocityTermsNeverOvershootLikeAFullHermite) {
  // r = 0 at both captured ends, velocity 1 into the gap on the left: the correction may bulge by at most 2 frames
  // of it, however long the gap (a cubic Hermite with that tangent would reach gap/4).
  for (int gap : {3, 8, 20, 60}) {
    const int T = gap + 4;
    Eigen::MatrixXd Y = Eigen::MatrixXd::Zero(T, 1);
    Y(0, 0) = -1;  // r(0) = -1, r(1) = 0: v_a = 1
    const std::vector<int> takes = {T};
    const CaptureData capture{&Y, &takes};
    const LinearDecoder decoder(Eigen::MatrixXd::Zero(1, 2), 0.0, 1.0);
    SynthesisResult r;
    r.latent = Eigen::MatrixXd::Zero(T, 2);
    r.source = Eigen::VectorXd::Constant(T, kNaN);
    r.source(0) = 0;
    r.source(1) = 1;
    r.source(T - 2) = T - 2;
    r.source(T - 1) = T - 1;
    const Eigen::MatrixXd P = capture_poses(decoder, r, capture);
    EXPECT_LE(P.col(0).segment(2, gap).maxCoeff(), 2.0) << gap;
    EXPECT_GE(P.col(0).segment(2, gap).minCoeff(), 0.0) << gap;
    EXPECT_GT(P(2, 0), 0.8) << gap;  // it does carry the velocity into the gap
    EXPECT_EQ(P(T - 2, 0), 0.0);
  }
}

// The Hermite blend's tests: a decoder whose mean is far off the capture, and a wavy latent path [T][2] with every
// frame generated (source NaN) until the test marks some captured.
const LinearDecoder& off_decoder() {
  static const LinearDecoder decoder((Eigen::MatrixXd(2, 2) << 0.4, -0.1, 0.2, 0.3).finished(), 0.05, 1.0);
  return decoder;
}

SynthesisResult wavy_generated(int T) {
  SynthesisResult r;
  r.latent.resize(T, 2);
  for (int t = 0; t < T; ++t) r.latent.row(t) = Eigen::RowVector2d(std::cos(0.7 * t), 0.1 * t);
  r.source = Eigen::VectorXd::Constant(T, kNaN);
  return r;
}

// The cubic Hermite at u in [0, 1] from p0 to p1 with tangents m0, m1 (per unit u): the tests' own oracle.
Eigen::RowVectorXd hermite(const Eigen::RowVectorXd& p0, const Eigen::RowVectorXd& m0, const Eigen::RowVectorXd& p1,
                           const Eigen::RowVectorXd& m1, double u) {
  return (2 * u * u * u - 3 * u * u + 1) * p0 + (u * u * u - 2 * u * u + u) * m0 + (3 * u * u - 2 * u * u * u) * p1 +
         (u * u * u - u * u) * m1;
}

TEST(CaptureDecoding, RunsBetweenCapturedFramesBlendWithTheirHermiteByTheirSpan) {
  // A bent curve of captured poses around a gap and a decoder whose mean is far off: with the capture's frame rate
  // given, each generated frame is (1 - w) H + w G, G the join without the rate (the GP's shape), H the cubic Hermite
  // of the captured poses at the gap's ends with their one-frame velocities, w = span / (1.6 s x fps) up to 1.
  const double fps = 15;
  for (int gap : {3, 5, 9, 15, 23, 30, 60}) {
    const int T = gap + 8, a = 3, b = a + gap + 1;  // captured 0..a and b..T-1
    Eigen::MatrixXd Y(T, 2);
    for (int i = 0; i < T; ++i) Y.row(i) = Eigen::RowVector2d(std::sin(0.3 * i), 0.02 * i * i);
    const std::vector<int> takes = {T};
    const LinearDecoder& decoder = off_decoder();
    SynthesisResult r = wavy_generated(T);
    for (int t = 0; t <= a; ++t) r.source(t) = t;
    for (int t = b; t < T; ++t) r.source(t) = t;
    const Eigen::MatrixXd G = capture_poses(decoder, r, CaptureData{&Y, &takes});
    const Eigen::MatrixXd P = capture_poses(decoder, r, CaptureData{&Y, &takes, fps});
    const double d = b - a, w = std::min(1.0, d / (kTransitionShapeSpanSeconds * fps));
    EXPECT_DOUBLE_EQ(transition_shape_weight(d, fps), w);
    const Eigen::RowVector2d ma = (Y.row(a) - Y.row(a - 1)) * d, mb = (Y.row(b + 1) - Y.row(b)) * d;
    for (int t = 0; t < T; ++t) {
      if (t <= a || t >= b) {
        EXPECT_EQ((P.row(t) - Y.row(t)).norm(), 0.0) << gap << " " << t;  // captured frames as they are
        continue;
      }
      const Eigen::RowVectorXd H = hermite(Y.row(a), ma, Y.row(b), mb, (t - a) / d);
      EXPECT_LT((P.row(t) - ((1 - w) * H + w * G.row(t))).norm(), 1e-12) << gap << " " << t;
    }
    if (w < 1) {
      EXPECT_GT((P - G).cwiseAbs().maxCoeff(), 1e-3) << gap;  // the blend does move short runs
    }
  }
  EXPECT_DOUBLE_EQ(transition_shape_weight(12, 0), 1.0);  // no frame rate: the GP's shape
  EXPECT_DOUBLE_EQ(transition_shape_weight(100, 15), 1.0);
}

TEST(CaptureDecoding, TheHermiteBlendReproducesALineAndLeavesOneSidedRuns) {
  const int T = 30;
  Eigen::MatrixXd Y(T, 2);
  for (int i = 0; i < T; ++i) Y.row(i) = Eigen::RowVector2d(0.02 * i, -0.01 * i + 0.3);
  const std::vector<int> takes = {T};
  const LinearDecoder& decoder = off_decoder();
  SynthesisResult r = wavy_generated(T);
  for (int t : {0, 1, 2, 9, 10, 11}) r.source(t) = t;  // a run between captured frames, then a free run to the end
  const Eigen::MatrixXd G = capture_poses(decoder, r, CaptureData{&Y, &takes});
  const Eigen::MatrixXd P = capture_poses(decoder, r, CaptureData{&Y, &takes, 15.0});
  // Between frames 2 and 9 the decoder's residuals are not a line, but a line of poses is its own Hermite, so only
  // the GP's share w of their bend stays: P - Y = w (G - Y) there.
  const double w = transition_shape_weight(7, 15);
  EXPECT_LT(w, 0.5);
  for (int t = 3; t < 9; ++t) EXPECT_LT((P.row(t) - Y.row(t) - w * (G.row(t) - Y.row(t))).norm(), 1e-12) << t;
  // The run after frame 11 has no captured frame after it: left as the join made it.
  EXPECT_EQ((P.bottomRows(T - 12) - G.bottomRows(T - 12)).cwiseAbs().maxCoeff(), 0.0);
  // A captured frame with no captured neighbour outside the run (frame 0 here) gives the Hermite no velocity there.
  Eigen::MatrixXd bent = Y;
  for (int i = 0; i < T; ++i) bent(i, 1) += 0.01 * i * i;
  SynthesisResult q = wavy_generated(T);
  for (int t : {0, 7, 8}) q.source(t) = t;
  const Eigen::MatrixXd Gq = capture_poses(decoder, q, CaptureData{&bent, &takes});
  const Eigen::MatrixXd Pq = capture_poses(decoder, q, CaptureData{&bent, &takes, 15.0});
  const double d = 7, wq = transition_shape_weight(d, 15);
  const Eigen::RowVectorXd mb = (bent.row(8) - bent.row(7)) * d;
  for (int t = 1; t < 7; ++t) {
    const Eigen::RowVectorXd H = hermite(bent.row(0), Eigen::RowVectorXd::Zero(2), bent.row(7), mb, t / d);
    EXPECT_LT((Pq.row(t) - ((1 - wq) * H + wq * Gq.row(t))).norm(), 1e-12) << t;
  }
}

TEST(CaptureDecoding, RemovesTheDecodersTremorThatGpMeanDecodingKeeps) {
  const Fixture f = smooth_table(11);
  const DampedPredictor p;
  const LinearDecoder rough(mixing(), 0.01, 40.0);
  const Eigen::MatrixXd Y = LinearDecoder(mixing(), 0.0, 1.0).decode(f.table.latent);  // the capture: smooth
  const CaptureData capture{&Y, &f.take_lengths};
  const SynthesisResult r = synthesize(labels_with_runs({30, 25, 40, 35, 30}), f.table, p, p);
  const Eigen::MatrixXd gp = decode_synthesis(rough, r, Decoding::kGpMean, capture, 15, 30, 320);
  const Eigen::MatrixXd cap = decode_synthesis(rough, r, Decoding::kCapture, capture, 15, 30, 320);
  ASSERT_EQ(cap.rows(), 320);
  const Eigen::MatrixXd real = resample_latent(Y, 15, 30, 2 * Y.rows());
  EXPECT_LT(mean_jerk(cap), 0.5 * mean_jerk(gp));
  EXPECT_LT(mean_jerk(cap), 2.0 * mean_jerk(real));
  // gp-mean decoding is the paper's: the latent path resampled and decoded.
  EXPECT_EQ((gp - rough.decode(resample_latent(r.latent, 15, 30, 320))).norm(), 0.0);
}

TEST(CaptureDecoding, AllGeneratedIsTheDecoderMeanAndBadInputIsRefused) {
  const Fixture f = smooth_table(13);
  const LinearDecoder decoder(mixing(), 0.01, 40.0);
  const Eigen::MatrixXd Y = decoder.decode(f.table.latent);
  const CaptureData capture{&Y, &f.take_lengths};
  SynthesisResult r;
  r.latent = f.table.latent.topRows(12);
  r.source = Eigen::VectorXd::Constant(12, kNaN);
  EXPECT_EQ((capture_poses(decoder, r, capture) - decoder.decode(r.latent)).norm(), 0.0);
  r.source(3) = static_cast<double>(Y.rows());  // past the last row
  EXPECT_THROW(capture_poses(decoder, r, capture), std::invalid_argument);
  r.source(3) = -0.5;
  EXPECT_THROW(capture_poses(decoder, r, capture), std::invalid_argument);
  r.source(3) = kNaN;
  const std::vector<int> wrong = {5};
  EXPECT_THROW(capture_poses(decoder, r, CaptureData{&Y, &wrong}), std::invalid_argument);
  EXPECT_THROW(decode_synthesis(decoder, r, Decoding::kCapture, CaptureData{}, 15, 30, 24), std::invalid_argument);
  EXPECT_THROW(decode_synthesis(decoder, r, Decoding::kCapture, CaptureData{&Y, &f.take_lengths, 30.0}, 15, 30, 24),
               std::invalid_argument);  // a capture at another rate than the synthesis
  EXPECT_NO_THROW(decode_synthesis(decoder, r, Decoding::kCapture, CaptureData{&Y, &f.take_lengths, 15.0}, 15, 30, 24));
  EXPECT_NO_THROW(decode_synthesis(decoder, r, Decoding::kGpMean, CaptureData{}, 15, 30, 24));
  r.source.resize(5);
  EXPECT_THROW(capture_poses(decoder, r, capture), std::invalid_argument);
}

TEST(Decodings, NamesRoundTripAndTheDefaultComesFirst) {
  ASSERT_FALSE(all_decodings().empty());
  EXPECT_EQ(all_decodings().front(), kDefaultDecoding);
  for (Decoding d : all_decodings()) EXPECT_EQ(parse_decoding(decoding_name(d)), d);
  EXPECT_EQ(decoding_names(), "capture, gp-mean");
  try {
    parse_decoding("gp");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("capture, gp-mean"), std::string::npos);
  }
}

}  // namespace
}  // namespace coverbal::synth
