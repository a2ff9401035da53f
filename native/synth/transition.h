// SPDX-License-Identifier: GPL-3.0-or-later
// Transitions between motion segments by GP interpolation in latent space (Chiu & Marsella 2014, sec. 3.3).
//
// Paper (1-based): a path of length M, path[1], path[2] known (end of the previous segment),
// path[M-1], path[M] known (start of the next one).
//   forward[i]  = f(forward[i-2], forward[i-1])      i = 3 .. M-2   (forward[1..2] = path[1..2])
//   backward[i] = g(backward[i+2], backward[i+1])    i = M-2 .. 3   (backward[M-1..M] = path[M-1..M])
//   path[i]     = (forward[i] (M-1-i) + backward[i] (i-2)) / (M-3)
// Each direction runs on its own trajectory (path[i] needs both, so neither can feed on the blend). The
// weights are linear in i: at i = 3 forward has (M-4)/(M-3) and backward 1/(M-3); at i = M-2 the reverse;
// extended to i = 2 and i = M-1 they give 1 to the known point, so the blend meets both ends.
//
// Code (0-based, k = i - 1): rows 0, 1, M-2, M-1 are the known points, rows k = 2 .. M-3 are generated:
//   forward[k]  = f(forward[k-2], forward[k-1])      k = 2 .. M-3
//   backward[k] = g(backward[k+2], backward[k+1])    k = M-3 .. 2
//   path[k]     = (forward[k] (M-2-k) + backward[k] (k-1)) / (M-3)
// M = 4 has no generated frame (a cut); M = 5 is the smallest real transition (one frame, weights 1/2, 1/2).
//
// Adaptive length (sec. 3.3.1): start at a short M, accept when the mean-square difference along the
// trajectory, MSD = 1/(M-1) sum_{k=0}^{M-2} |path[k+1] - path[k]|^2 (the mean squared latent step of the whole
// transition, joins to the known points included), is at most a threshold; else lengthen by a step and retry,
// up to a limit. A transition between distant points needs more frames to keep its steps as small as real
// motion's. The default threshold comes from the training latent paths (segments.h, latent_step_statistics).
#pragma once

#include <functional>
#include <optional>

#include <Eigen/Core>

#include "synth/latent_model.h"

namespace coverbal::synth {

// The four known points of a transition, each [Q].
struct TransitionEnds {
  Eigen::VectorXd first, second;         // path[0], path[1]: the previous segment's last two frames
  Eigen::VectorXd second_last, last;     // path[M-2], path[M-1]: the next segment's first two frames
};

struct TransitionPath {
  Eigen::MatrixXd path;      // [M][Q]; rows 0, 1, M-2, M-1 equal the ends exactly
  Eigen::MatrixXd forward;   // [M][Q]; forward trajectory (rows 0..M-3 meaningful, M-2.. copied ends)
  Eigen::MatrixXd backward;  // [M][Q]; backward trajectory (rows 2..M-1 meaningful, 0..1 copied ends)
  double mean_square_step = 0;  // MSD of `path` (see above)
  // Diagnostic, not used for acceptance: mean over the generated rows of |forward[k] - backward[k]|^2, how much the
  // two directions disagree before blending (0 when M = 4).
  double mean_square_disagreement = 0;
};

// Builds the transition of length M >= 4 (M = 4: no generated rows). Throws std::invalid_argument on M < 4
// or mismatched dimensions (including a predictor returning the wrong size).
TransitionPath interpolate_transition(const TransitionEnds& ends, int length, const LatentPredictor& forward,
                                      const LatentPredictor& backward);

// MSD of a path [M][Q], M >= 2: mean over the M-1 steps of the squared step length.
double mean_square_step(const Eigen::MatrixXd& path);

struct TransitionSearchParams {
  int start_length = 6;   // first M tried (>= 5): 2 generated frames between the known pairs
  int max_length = 30;    // last M tried (2 s at 15 fps)
  int length_step = 2;    // M grows by this much per retry (>= 1)
  double threshold = 0;   // accept when MSD <= threshold (> 0 required here; synthesis derives a default)
  void check() const;     // throws std::invalid_argument
};

struct TransitionSearchResult {
  bool accepted = false;
  int length = 0;          // M of the accepted path, or of the last one tried
  int tries = 0;           // lengths tried
  TransitionPath path;     // accepted path, or the last one tried (empty when none was feasible)
};

// The forward trajectory from two points, forward[k] k = 2, 3, ... as above, computed as far as it is asked for and
// kept. Every length a search tries runs f from the same two points while the left ends stay put (the stream's: its
// emitted frames), and so do a stream's candidates and its fallback: one ForwardRun serves them all with each
// prediction made once. Rows are the same numbers interpolate_transition and roll_forward compute.
class ForwardRun {
 public:
  explicit ForwardRun(const LatentPredictor& forward) : forward_(forward) {}
  // Starts over from (first, second) unless they equal the points the kept rows come from (exactly).
  void start(const Eigen::VectorXd& first, const Eigen::VectorXd& second);
  // Rows [0, count) of the trajectory after `second`, [count][Q]: row r = forward[r + 2] = f(row r-2, row r-1).
  // Computes what is missing; the view stays valid until the next start() or a longer rows() (which may reallocate).
  Eigen::Ref<const Eigen::MatrixXd> rows(Eigen::Index count);
  Eigen::Index computed() const { return computed_; }
  long predictions() const { return predictions_; }  // made since construction (a diagnostic for tests)

 private:
  const LatentPredictor& forward_;
  Eigen::VectorXd first_, second_;
  Eigen::MatrixXd rows_;  // [capacity][Q], rows [0, computed_) valid
  Eigen::Index computed_ = 0;
  long predictions_ = 0;
  bool started_ = false;
};

// Ends for a trial length M, or nullopt when M does not fit (e.g. the neighbouring segments are too short to
// give up the frames). Synthesis uses this because the known points move as a longer transition eats further
// into its neighbours. Lengths are tried in increasing order and the search stops at the first that does not fit.
using EndsForLength = std::function<std::optional<TransitionEnds>(int length)>;

TransitionSearchResult search_transition(const EndsForLength& ends_for_length, const LatentPredictor& forward,
                                         const LatentPredictor& backward, const TransitionSearchParams& params);
// The same search, its forward trajectories taken from `run` (which holds the forward predictor): the result equals
// the one above.
TransitionSearchResult search_transition(const EndsForLength& ends_for_length, ForwardRun& run,
                                         const LatentPredictor& backward, const TransitionSearchParams& params);

// Fixed ends (the same four points for every length).
TransitionSearchResult search_transition(const TransitionEnds& ends, const LatentPredictor& forward,
                                         const LatentPredictor& backward, const TransitionSearchParams& params);

// Free-running forward dynamics: frames x_t = f(x_{t-2}, x_{t-1}) from the two given frames, count rows [count][Q].
// The fallback when no transition into the next segment is acceptable.
Eigen::MatrixXd roll_forward(const Eigen::VectorXd& before_last, const Eigen::VectorXd& last, long count,
                             const LatentPredictor& forward);

}  // namespace coverbal::synth
