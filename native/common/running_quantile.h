// SPDX-License-Identifier: GPL-3.0-or-later
// Order statistics over the last `window` values of a stream: a ring of the values in arrival order beside the
// same values kept sorted. push() is O(window) (one insertion and at most one removal, by moving elements in
// place), rank() O(1), median_abs_deviation() O(window). Memory is fixed at construction; nothing allocates after.
//
// Conventions are those of the whole-recording statistics it stands in for (audio/features.cpp): with n values
// sorted ascending s[0..n), rank(r) = s[r], the median is s[n / 2] (the upper one for even n), the q-quantile is
// s[floor(q * n)] clamped to n - 1 (the 10th percentile s[n / 10]), and the median absolute deviation around c is
// element n / 2 of the sorted |s[i] - c|.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace coverbal {

class RunningQuantile {
 public:
  // window >= 1 values; throws std::invalid_argument otherwise.
  explicit RunningQuantile(std::size_t window) : window_(window) {
    if (window == 0) throw std::invalid_argument("RunningQuantile: window must be at least 1");
    ring_.resize(window);
    sorted_.reserve(window);
  }

  // Adds v (NaN is refused: std::invalid_argument), dropping the oldest value once `window` are held.
  void push(double v) {
    if (std::isnan(v)) throw std::invalid_argument("RunningQuantile: NaN");
    if (sorted_.size() == window_) {
      const double old = ring_[head_];
      sorted_.erase(std::lower_bound(sorted_.begin(), sorted_.end(), old));
    }
    sorted_.insert(std::upper_bound(sorted_.begin(), sorted_.end(), v), v);
    ring_[head_] = v;
    head_ = (head_ + 1) % window_;
  }

  void clear() {
    sorted_.clear();
    head_ = 0;
  }
  std::size_t size() const { return sorted_.size(); }
  bool empty() const { return sorted_.empty(); }
  std::size_t window() const { return window_; }

  // s[r]; r < size().
  double rank(std::size_t r) const { return sorted_.at(r); }
  double median() const { return rank(sorted_.size() / 2); }
  double quantile(double q) const {
    const std::size_t n = sorted_.size();
    const double pos = std::floor(std::clamp(q, 0.0, 1.0) * static_cast<double>(n));
    return rank(std::min(n - 1, static_cast<std::size_t>(pos)));
  }
  double max() const { return rank(sorted_.size() - 1); }

  // Element n / 2 of the sorted |s[i] - centre|: the deviations ascend outwards from where centre would be
  // inserted, so a merge of the two runs (leftwards and rightwards) reaches it in n / 2 + 1 steps.
  double median_abs_deviation(double centre) const {
    const std::size_t n = sorted_.size();
    if (n == 0) throw std::out_of_range("RunningQuantile: no values");
    std::size_t right = static_cast<std::size_t>(std::lower_bound(sorted_.begin(), sorted_.end(), centre) - sorted_.begin());
    std::size_t left = right;  // next candidate on the left is left - 1
    double dev = 0;
    for (std::size_t taken = 0; taken <= n / 2; ++taken) {
      const bool has_left = left > 0, has_right = right < n;
      const double dl = has_left ? centre - sorted_[left - 1] : 0, dr = has_right ? sorted_[right] - centre : 0;
      if (has_right && (!has_left || dr <= dl)) {
        dev = dr;
        ++right;
      } else {
        dev = dl;
        --left;
      }
    }
    return dev;
  }

 private:
  std::size_t window_;
  std::vector<double> ring_;    // [window], arrival order, slot head_ is the next to overwrite
  std::vector<double> sorted_;  // the held values, ascending
  std::size_t head_ = 0;
};

}  // namespace coverbal
