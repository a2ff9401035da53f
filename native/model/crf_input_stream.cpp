// SPDX-License-Identifier: GPL-3.0-or-later
#include "model/crf_input_stream.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace coverbal::model {

namespace {

using FT = audio::FeatureTrack;

// features.cpp column_defined() on a row: speaking, and for f0 and NAQ a value.
bool defined(const audio::FeatureRow& row, int col) {
  if (!row.speaking) return false;
  if (col == FT::kF0 || col == FT::kNaq) return row.values[static_cast<std::size_t>(col)] != 0;
  return true;
}

}  // namespace

CrfInputStream::CrfInputStream(CrfInput input, std::size_t window)
    : input_(input),
      columns_(input == CrfInput::kNormalized || input == CrfInput::kValues ? FT::kDims : FT::kDims + 1),
      window_(window),
      log2_f0_(std::max<std::size_t>(window, 1)),
      energy_(std::max<std::size_t>(window, 1)) {
  if (window == 0) throw std::invalid_argument("CrfInputStream: window must be at least 1 frame");
  if (input == CrfInput::kNormalized || input == CrfInput::kNormalizedAndSpeaking)
    for (auto& r : ring_) r.assign(window, 0.0);
}

void CrfInputStream::clear() {
  log2_f0_.clear();
  energy_.clear();
  head_.fill(0);
  count_.fill(0);
  sum_.fill(0);
  sum2_.fill(0);
}

void CrfInputStream::push(const audio::FeatureRow& row, double* out) {
  const auto& v = row.values;
  switch (input_) {
    case CrfInput::kValues:
    case CrfInput::kValuesAndSpeaking:
      for (int d = 0; d < FT::kDims; ++d) out[d] = v[static_cast<std::size_t>(d)];
      break;
    case CrfInput::kRelativeAndSpeaking: {
      if (row.speaking) {
        energy_.push(v[FT::kEnergy]);
        if (v[FT::kF0] > 0) log2_f0_.push(std::log2(v[FT::kF0]));
      }
      for (int d = 0; d < FT::kDims; ++d) out[d] = v[static_cast<std::size_t>(d)];
      if (v[FT::kF0] > 0) out[FT::kF0] = 12.0 * (std::log2(v[FT::kF0]) - (log2_f0_.empty() ? 0.0 : log2_f0_.median()));
      if (row.speaking) out[FT::kEnergy] -= energy_.median();
      break;
    }
    case CrfInput::kNormalized:
    case CrfInput::kNormalizedAndSpeaking:
      for (int d = 0; d < FT::kDims; ++d) {
        const auto u = static_cast<std::size_t>(d);
        if (!defined(row, d)) {
          out[d] = 0;
          continue;
        }
        if (count_[u] == window_) {  // drop the oldest
          const double old = ring_[u][head_[u]];
          sum_[u] -= old;
          sum2_[u] -= old * old;
          --count_[u];
        }
        ring_[u][head_[u]] = v[u];
        head_[u] = (head_[u] + 1) % window_;
        sum_[u] += v[u];
        sum2_[u] += v[u] * v[u];
        ++count_[u];
        // features.cpp compute_stats(): population variance, the deviation floored at 1e-9.
        const double n = static_cast<double>(count_[u]);
        const double mean = sum_[u] / n;
        const double sd = std::max(1e-9, std::sqrt(std::max(0.0, sum2_[u] / n - mean * mean)));
        out[d] = (v[u] - mean) / sd;
      }
      break;
  }
  if (columns_ == FT::kDims + 1) out[FT::kDims] = row.speaking ? 1.0 : 0.0;
}

}  // namespace coverbal::model
