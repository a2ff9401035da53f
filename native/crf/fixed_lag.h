// SPDX-License-Identifier: GPL-3.0-or-later
// Viterbi decoding of a chain that arrives one frame at a time, with a fixed lag: the streaming form of
// ChainInference::viterbi (crf/chain.h), for labelling speech while it is spoken.
//
// With the score of crf/chain.h, s(y) = start[y0] + sum_t unary[t][y_t] + sum_{t>=1} transition[y_{t-1}][y_t]
// + end[y_{T-1}], the decoder keeps Viterbi's delta (the best score of a path ending in each label at the newest
// frame t, shifted by its maximum as the offline recursion does) and the backpointers of the last `lag` frames:
//   delta[0][k] = start[k] + unary[0][k]
//   delta[t][k] = unary[t][k] + max_j(delta[t-1][j] + transition[j][k]) - max over k of the same,
//   back[t][k]  = argmax_j (ties towards the lower label, as offline).
// Once frame t has arrived, the label of frame t - lag is decided: the best label at t (argmax_k delta[t][k], no
// end weight: the chain may go on) followed back `lag` steps. A decided label is never revised. finish() ends the
// chain: the best last label now includes end[k], and the frames not yet decided (at most `lag`) are read back
// from it, which is exactly the offline path's tail. So:
//   - lag >= T (no frame decided before finish): the labels equal ChainInference::viterbi's, bit for bit (same
//     arithmetic, same ties);
//   - lag = 0: each frame's label is argmax_k delta[t][k], decided as it arrives (so never with the end weights);
//   - in between, each label is the offline path's given the `lag` frames that follow (the latency in frames).
// Memory is fixed at construction ([lag][K] backpointers in a ring, [K] delta): push() allocates nothing, and
// costs O(K^2 + lag).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "crf/chain.h"

namespace coverbal::crf {

class FixedLagViterbi {
 public:
  // chain: K labels (checked); lag >= 0 frames. Throws std::invalid_argument otherwise.
  FixedLagViterbi(const ChainWeights& chain, int lag);

  // Adds the next frame's unary scores unary[0..K). Returns true and sets *label when a frame became decided
  // (the frame decided is frames_decided() - 1 after the call): from the (lag + 1)-th push on, one per push.
  bool push(const double* unary, int* label);

  // Ends the chain: appends the labels of the frames not yet decided to `out` (oldest first; at most lag, none
  // if nothing was pushed) and resets the decoder for the next chain.
  void finish(std::vector<int>& out);

  // Forgets the chain without deciding its last frames.
  void reset();

  int lag() const { return lag_; }
  int num_labels() const { return static_cast<int>(chain_.start.size()); }
  long long frames_pushed() const { return pushed_; }
  long long frames_decided() const { return decided_; }

 private:
  int best_label(bool with_end) const;
  int trace_back(int label, int steps) const;  // follows back[] from the newest frame `steps` frames back
  int* back_row(long long frame) { return back_.data() + static_cast<Eigen::Index>(frame % ring_) * num_labels(); }
  const int* back_row(long long frame) const {
    return back_.data() + static_cast<Eigen::Index>(frame % ring_) * num_labels();
  }

  ChainWeights chain_;
  int lag_;
  long long ring_;                 // frames of backpointers kept: max(lag, 1)
  Eigen::VectorXd delta_, next_;   // [K]
  Eigen::VectorXi back_;           // [ring][K]
  long long pushed_ = 0, decided_ = 0;
};

}  // namespace coverbal::crf
