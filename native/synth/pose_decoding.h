// SPDX-License-Identifier: GPL-3.0-or-later
// From a synthesized latent path (synth/synthesize.h) to poses at the output frame rate. Two decodings:
//
//   gp-mean   The paper's (Chiu & Marsella 2014, sec. 3): the latent path is resampled to the output rate
//             (Catmull-Rom, synth/resample.h) and every frame is the GP mean of its latent point. The GP mean
//             reconstructs a training pose with about 1.5-1.8 cm of error that changes from frame to frame, so
//             copied segments tremble (docs/synthesis.md, "Decoding").
//   capture   (the default) Frames a piece copies from a training segment play the captured poses of that
//             segment: y(t) = the Catmull-Rom spline of the take's pose vectors at SynthesisResult::source[t]
//             (the piece's time warp and beat timing applied; the spline stays inside the take). Generated frames
//             (transitions, the fallback's free run) are the GP mean of their latent points plus a correction
//             that joins them to the captured frames around them with continuous position and velocity:
//               r(t) = y(t) - mean(x(t))          the GP's reconstruction error at a captured frame
//               for a run of generated frames strictly between captured frames a and b (d = b - a, u = (t - a)/d):
//               c(t) = r(a) + (r(b) - r(a)) u + (v_a - m) g(t - a) (1 - s(u)) - (v_b - m) g(b - t) s(u)
//               m = (r(b) - r(a)) / d,   s(u) = 3u^2 - 2u^3,   g(τ) = 2 (1 - 2^-τ)
//               v_a = r(a) - r(a-1), v_b = r(b+1) - r(b)   (0 where that neighbour is not captured)
//               pose(t) = mean(x(t)) + c(t)
//             The base is the residual's linear blend; each velocity term adds, on its side, the difference
//             between the captured frames' residual velocity and the blend's: one frame of it, then half as much
//             each further frame (g(1) - g(0) = 1), faded out by the smoothstep s before the other side. So the pose
//             and its one-frame velocity continue those of the captured frames on both sides (up to s(1/d),
//             3/d^2 of the velocity difference), a straight line of residuals is reproduced exactly, and the
//             correction never bulges more than 2 frames of the velocity difference, where a cubic Hermite's
//             full tangents would reach d/4 frames of it in a long run. A run at the start or end of the track has
//             one captured side: the missing side takes that side's r and v = 0.
//             Shape: a run with captured frames on both sides is then blended with the cubic Hermite of the
//             captured poses themselves (position and one-frame velocity at a and b, the tangents d v_a and d v_b
//             in u):
//               pose(t) = (1 - w) H(t) + w (mean(x(t)) + c(t)),   w = min(1, d / (kTransitionShapeSpanSeconds fps))
//             Both terms continue position and velocity at both ends, so the blend does too. Over a short span
//             the motion is mostly set by its ends and the GP's latent path adds more error than shape; over a
//             long one the Hermite is far too smooth and wrong in the middle. On real gaps cut out of the ZEGGS
//             takes (scripts/eval/gaps.py, the gap ends training frames as a transition's are), the weight that
//             gave the lowest position error with the jerk at least 0.7x the real gap's grew about linearly with the
//             span on both takes (0.2-0.3 at 0.4 s, 0.3-0.4 at 0.67 s, 0.7 at 1.07 s, 1 or none at 2.07 s): a
//             straight line through 0 fitted to each take gives 1.63 s and 1.59 s for full weight (docs/synthesis.md,
//             "Transitions"; scripts/eval/gap_blend.py). fps <= 0 (CaptureData::fps unset): w = 1, the GP's shape throughout.
//             The model-rate poses are then resampled to the output rate with the same Catmull-Rom as latent paths
//             (pose vectors are continuous exp maps along each take).
//
// Shapes: latent [T][Q] and source [T] at the model rate; training poses [N][D] (the rows of the segment table's
// latent matrix, takes back to back with lengths summing to N); output [frame_count_out][D].
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "synth/latent_model.h"
#include "synth/synthesize.h"

namespace coverbal::synth {

enum class Decoding { kCapture, kGpMean };
constexpr Decoding kDefaultDecoding = Decoding::kCapture;

const char* decoding_name(Decoding decoding);                   // "capture", "gp-mean"
Decoding parse_decoding(const std::string& name);               // throws std::invalid_argument listing the names
std::string decoding_names(const char* separator = ", ");       // every decoding, the default first
const std::vector<Decoding>& all_decodings();                   // the same, as values

// The span between a generated run's captured frames at which its shape is the GP's alone (see "Shape" above).
constexpr double kTransitionShapeSpanSeconds = 1.6;
// The GP's weight w in a generated run whose captured frames are `span_frames` apart at `fps` (<= 0: 1).
double transition_shape_weight(double span_frames, double fps);

// The training capture that `capture` decoding plays: pose vectors [N][D] and the takes' lengths (sum N).
struct CaptureData {
  const Eigen::MatrixXd* poses = nullptr;
  const std::vector<int>* sequence_lengths = nullptr;
  double fps = 0;  // the capture's (the model's) frame rate: the Hermite blend of generated runs; 0: none
  // Both given, take lengths >= 1 summing to the poses' rows, poses finite; throws std::invalid_argument.
  void check() const;
};

// The join step of `capture` decoding on its own: known_poses [T][D] where known[t] (its other rows are ignored),
// elsewhere mean [T][D] plus the correction c(t) above, blended with the Hermite of the known poses at the rows'
// frame rate fps (<= 0: no blend). Also what the evaluation's gap test fills real gaps with.
Eigen::MatrixXd join_generated_runs(const Eigen::MatrixXd& mean, const Eigen::MatrixXd& known_poses,
                                    const std::vector<bool>& known, double fps);

// Poses at the model rate [T][D] for `capture` decoding (see above). result.latent and result.source: [T].
// source values outside [0, N-1] throw std::invalid_argument.
Eigen::MatrixXd capture_poses(const PoseDecoder& decoder, const SynthesisResult& result, const CaptureData& capture);

// Poses at the output rate [frame_count_out][D] by either decoding. `capture` needs capture.poses, and a capture.fps
// (where given) equal to fps_in (else std::invalid_argument); `gp-mean` ignores it (decode_resampled of result.latent).
Eigen::MatrixXd decode_synthesis(const PoseDecoder& decoder, const SynthesisResult& result, Decoding decoding,
                                 const CaptureData& capture, double fps_in, double fps_out, long frame_count_out);

}  // namespace coverbal::synth
