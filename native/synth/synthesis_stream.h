// SPDX-License-Identifier: GPL-3.0-or-later
// Gesture synthesis as a stream: labels arrive one model frame at a time (live, from model/stream_labels.h) and each
// frame's pose leaves with its label, final. The offline synthesize() (synth/synthesize.h) knows every label run's
// length and rewrites frames on both sides of a boundary; a stream knows neither, so here:
//
//  1. Selection when a run starts (or the piece playing runs out while its label goes on): the offline cost with the
//     run's remaining length, which a stream cannot know, replaced by its expectation from the training runs of that
//     label: with e frames of the run played so far (0 at a label change), r_l(e) = the mean of (L - e) over the
//     training segments of label l longer than e (half the longest when none is). Segments too short to hold a
//     transition's right end (shorter than transition_start_length - 2) are left out after the first frame while a
//     longer one of the label exists: they could only ever give the fallback.
//       cost(c) = distance_weight |X[c.start] - x_{t-1}|^2 / latent_variance + length_weight a(ln(c.length / r_l(e)))
//               + repeat_penalty [c among the last repeat_window segments played] + variation u_c
//       a(z) = -z for a segment shorter than expected (z < 0), kLongerSegmentWeight z for a longer one: offline's
//     cost is symmetric because it fits the segment to a run it knows; here a segment longer than the run is cut at the
//     label change, a transition the run's end brings anyway, while a shorter one ends in a chain, one transition more.
//     (With the symmetric cost the stream was 1.25x offline's jerk and wrist speed on take 001, 1.08x and 1.07x on 003;
//     with kLongerSegmentWeight 0.5, the one value tried, 1.19x / 1.15x and 1.01x / 1.02x; jfk.flac in offline's band
//     either way; measured before both decodings blended generated runs with the captured poses' Hermite.)
//     (no distance term for the first frame of the stream; u_c drawn for every candidate, as offline).
//  2. Playing. A piece plays its segment until the label changes (cut) or the piece ends (chain the next segment of
//     the same label). A stream cannot know how long a run will last, so nothing is squeezed to fit it; a segment
//     shorter than the run's expected remaining length r_l(e) is stretched towards it, as offline stretches a segment
//     into a run it nearly fills: length = min(round(r_l(e)), 1 + (S - 1) / (1 - max_time_warp)), the rows at
//     k (S - 1) / (length - 1) (time_warp_clip: the latent rows' Catmull-Rom; the captured poses' for `capture`).
//     So a piece never plays faster than captured, nor slower than 1 - max_time_warp of it, and fewer pieces chain
//     inside long runs (on ZEGGS take 001 the stream's jerk went from 1.47 to 1.23 x offline's, its wrist speed from
//     1.35 to 1.24 x). max_time_warp 0: captured speed throughout.
//  3. Transition into the new piece, forward only: the known points are the last two frames already emitted,
//     x_{b-2} and x_{b-1} (a stream's first frame counts twice), and the new piece's rows M - 4 and M - 3 (the
//     segment as stretched in 2; the piece keeps its timing: its row k would play at frame b + k); the M - 4
//     generated frames (synth/transition.h) take the place of the piece's first M - 4 rows. So no emitted frame is
//     ever rewritten and a label change moves the pose at its own frame: the stream adds no latency to the labels'.
//     Lengths are searched as offline (M <= piece length + 2 so that both right known points lie in the piece).
//  4. Fallback (sec. 3.3.1). Where no length is accepted into the chosen segment, the next cheapest segments of the
//     label by the cost of 1 are tried in turn, kTransitionCandidates in all (offline can eat back into the frames
//     before a join, a stream cannot, so its joins are rejected more often: with a model of one ZEGGS take, 8-13 of
//     55-63 joins against offline's 3-5 of 29-32, each one free run of f; with two candidates 2-4 (three: 1-4), and on
//     the other take's speech the stream's jerk went from 1.34x to 1.18x offline's, its 4-15 Hz wrist power from
//     2.8x to 1.8x; the demo model's joins were all accepted before, so nothing changed there). When none of them
//     takes a transition, the piece of the cheapest is dropped: f runs alone from x_{b-2}, x_{b-1} over the frames it
//     would have played, then the next piece of the label transitions from that path. A planning step that tries
//     every candidate costs that many backward runs per length (the forward run from x_{b-2}, x_{b-1} is one for
//     all of them and the fallback: ForwardRun, synth/transition.h). Measured before the forward run was shared,
//     with that model the longest 10 ms push took 13-15 ms with one candidate, 15 ms (`default`) / 22 ms (`low`)
//     with two and 23-24 ms with three (scripts/bench.py, one run), hence two.
//  5. Poses. `capture` decoding (synth/pose_decoding.h): a played frame is its captured pose; generated frames are
//     the GP mean plus join_generated_runs' correction, anchored on the two emitted frames before (their residuals
//     y - mean(x), whatever they were) and the two captured frames after, so pose and velocity continue on both
//     sides; the fallback's free run has only the left anchor. `gp-mean` decoding: the GP mean of every frame.
//
// Planning happens at a cut or a chain (about once a second of speech) and is where the work and the allocations
// are (the transition search, the GP mean of the generated frames); a frame that continues a piece only copies a
// planned row. After push() the next frame's planned pose is known (planned_pose()): what SplineStream
// (synth/spline_stream.h) needs for its tangent. It is final unless the next label changes.
//
// Shapes: Q = table.dimension(), D = the poses' columns (capture.poses, or the decoder's output for gp-mean).
#pragma once

#include <cstdint>
#include <deque>
#include <random>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "synth/latent_model.h"
#include "synth/pose_decoding.h"
#include "synth/segments.h"
#include "synth/synthesize.h"
#include "synth/transition.h"

namespace coverbal::synth {

constexpr double kLongerSegmentWeight = 0.5;  // of the length cost, for a segment longer than the run is expected to be
constexpr int kTransitionCandidates = 2;       // segments tried for a transition, cheapest first, before the fallback
static_assert(kTransitionCandidates >= 1, "the cheapest segment is always tried");

struct SynthesisStreamCounts {
  long frames = 0;        // frames emitted
  long pieces = 0;        // pieces that started playing (segments, and fallback runs)
  long transitions = 0;   // accepted transitions
  long fallbacks = 0;     // pieces dropped for f's free run
  long discarded = 0;     // planned chains a label change replaced before they played
};

class SynthesisStream {
 public:
  // The table, predictors, decoder and capture must outlive the stream. capture: the training poses to play
  // (`capture` decoding), or nullptr for `gp-mean`. config as synthesize()'s, but beat timing is not streamed
  // (std::invalid_argument), max_time_warp bounds the stretch (item 2) and min_chain_frames does not apply.
  SynthesisStream(const SegmentTable& table, const LatentPredictor& forward, const LatentPredictor& backward,
                  const PoseDecoder& decoder, const CaptureData* capture, const SynthesisConfig& config = {});

  // The label of the next frame (frames() before the call). Returns its pose [D], final. InputError naming the frame
  // for a label without training segments.
  const Eigen::VectorXd& push(int label);
  long frames() const { return counts_.frames; }
  // The last frame's latent point [Q], and the training row it played (fractional inside a stretched piece; NaN:
  // generated).
  const Eigen::VectorXd& latent() const { return x_[1]; }
  double source() const { return last_source_; }
  // The next frame's pose [D] as planned (valid after the first push).
  const Eigen::VectorXd& planned_pose() const { return next_; }
  int dimension() const { return static_cast<int>(D_); }
  const SynthesisStreamCounts& counts() const { return counts_; }
  double transition_threshold() const { return search_.threshold; }

 private:
  int choose(int label, bool first);  // ranks the label's segments by cost into ranked_; returns the cheapest
  double expected_remaining(int label, long elapsed) const;
  long piece_length(const MotionSegment& seg) const;      // frames to play the segment in (stretched or not)
  void stretch_piece(const MotionSegment& seg, long length);  // piece_x_, piece_source_
  void plan_start(int segment);
  void plan_into();  // transition from the emitted frames into one of the first ranked_ segments, or the fallback
  bool plan_transition(int segment);  // false: no length accepted (nothing planned)
  void finish_plan(long generated, int segment, bool dropped);
  void check_label(int label) const;

  const SegmentTable& table_;
  const LatentPredictor& backward_;
  const PoseDecoder& decoder_;
  const CaptureData* capture_;
  ForwardRun run_;  // f from the emitted frames, shared by a plan's candidates, their lengths and the fallback
  SynthesisConfig config_;
  TransitionSearchParams search_;
  Eigen::Index Q_ = 0, D_ = 0;
  std::mt19937_64 rng_;
  std::vector<std::vector<int>> by_label_;
  std::vector<std::vector<int>> run_lengths_;  // per label: its training segments' lengths, sorted
  long run_elapsed_ = 0;                        // frames of the current label run emitted
  double latent_scale_ = 1;
  double typical_ = 1;       // the expected remaining run length of the last choice (frames)
  double max_stretch_ = 1;   // 1 / (1 - max_time_warp)
  Eigen::MatrixXd piece_x_;  // the chosen segment's latent rows, stretched to the piece's length
  Eigen::VectorXd piece_source_;
  std::deque<int> recent_;
  std::vector<std::pair<double, int>> ranked_;  // the last choice's cheapest kTransitionCandidates (cost, segment)

  // The plan: rows [plan_pos_, plan_size_) are the frames to come, in order. Capacity: the longest segment stretched
  // by max_stretch_ (a transition takes the place of a piece's first rows; the fallback runs as long as the piece it
  // replaces).
  Eigen::MatrixXd plan_x_, plan_y_;
  Eigen::VectorXd plan_source_;
  Eigen::Index plan_pos_ = 0, plan_size_ = 0;
  int plan_segment_ = -1;      // the segment the plan plays (-1: fallback)
  enum class PlanKind { kStart, kTransition, kFallback } plan_kind_ = PlanKind::kStart;
  bool plan_started_ = false;  // its first frame was emitted
  // The two frames emitted last: x_[0] = x_{t-2}, x_[1] = x_{t-1} (and their poses).
  Eigen::VectorXd x_[2], y_[2];
  Eigen::VectorXd pose_, next_;
  double last_source_ = 0;
  int label_ = -1;
  SynthesisStreamCounts counts_;
};

}  // namespace coverbal::synth
