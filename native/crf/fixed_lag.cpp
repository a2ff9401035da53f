// SPDX-License-Identifier: GPL-3.0-or-later
#include "crf/fixed_lag.h"

#include <algorithm>
#include <stdexcept>

namespace coverbal::crf {

FixedLagViterbi::FixedLagViterbi(const ChainWeights& chain, int lag) : chain_(chain), lag_(lag) {
  chain_.check();
  if (chain_.num_labels() < 1) throw std::invalid_argument("FixedLagViterbi: the chain has no labels");
  if (lag < 0) throw std::invalid_argument("FixedLagViterbi: lag must be >= 0 frames");
  ring_ = lag > 0 ? lag : 1;
  const int K = num_labels();
  delta_.setZero(K);
  next_.setZero(K);
  back_.setZero(static_cast<Eigen::Index>(ring_) * K);
}

void FixedLagViterbi::reset() {
  pushed_ = 0;
  decided_ = 0;
}

int FixedLagViterbi::best_label(bool with_end) const {
  const int K = num_labels();
  int best_k = 0;
  double best = delta_[0] + (with_end ? chain_.end[0] : 0.0);
  for (int k = 1; k < K; ++k) {
    const double v = delta_[k] + (with_end ? chain_.end[k] : 0.0);
    if (v > best) {
      best = v;
      best_k = k;
    }
  }
  return best_k;
}

int FixedLagViterbi::trace_back(int label, int steps) const {
  // back_row(f) maps a label at frame f to the best label at f - 1; the newest frame is pushed_ - 1.
  for (int s = 0; s < steps; ++s) label = back_row(pushed_ - 1 - s)[label];
  return label;
}

bool FixedLagViterbi::push(const double* unary, int* label) {
  const int K = num_labels();
  if (pushed_ == 0) {
    for (int k = 0; k < K; ++k) delta_[k] = chain_.start[k] + unary[k];
  } else {
    const Eigen::MatrixXd& A = chain_.transition;
    int* back = back_row(pushed_);
    for (int k = 0; k < K; ++k) {
      int best_j = 0;
      double best = delta_[0] + A(0, k);
      for (int j = 1; j < K; ++j) {
        const double v = delta_[j] + A(j, k);
        if (v > best) {
          best = v;
          best_j = j;
        }
      }
      next_[k] = unary[k] + best;
      back[k] = best_j;
    }
    double top = next_[0];
    for (int k = 1; k < K; ++k) top = std::max(top, next_[k]);
    for (int k = 0; k < K; ++k) delta_[k] = next_[k] - top;
  }
  ++pushed_;
  if (pushed_ - 1 - lag_ < decided_) return false;  // frame pushed_ - 1 - lag does not exist yet
  *label = trace_back(best_label(false), lag_);
  ++decided_;
  return true;
}

void FixedLagViterbi::finish(std::vector<int>& out) {
  const long long left = pushed_ - decided_;
  if (left > 0) {
    const std::size_t first = out.size();
    out.resize(first + static_cast<std::size_t>(left));
    int label = best_label(true);
    for (long long s = 0; s < left; ++s) {  // newest first, written from the end
      out[first + static_cast<std::size_t>(left - 1 - s)] = label;
      if (s + 1 < left) label = back_row(pushed_ - 1 - s)[label];
    }
  }
  reset();
}

}  // namespace coverbal::crf
