// SPDX-License-Identifier: GPL-3.0-or-later
// The CRF's input rows (model/coverbal_model.h crf_input_matrix) of a stream of feature rows
// (audio/feature_stream.h), each row as soon as its feature row arrived. What the offline input takes from the
// whole utterance is taken from the rows so far, over the last `window` rows that contribute to each statistic
// (speaking rows for the energy, voiced speaking rows for f0, rows where a column is defined for its z-score):
//   relative+speaking   f0 in semitones re the median log2 f0 of the voiced speaking rows so far, energy in dB re
//                       the median energy of the speaking rows so far (offline: of the utterance)
//   normalized[+speaking]  z-scores with the mean and standard deviation of each column over the rows so far
//                       where it is defined (offline: FeatureTrack::stats of the utterance)
//   values[+speaking]   no statistics: the same as offline
// Row t's statistics include row t itself, so the last row of an utterance shorter than the window gets exactly
// the offline input's last row (the check in native/tests/test_model_crf_input_stream.cpp, with every row
// against the brute-force statistics of the rows before it). The first speaking row is its own reference: a
// relative input then reads 0 semitones and 0 dB. Memory is fixed at construction; push() allocates nothing.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "audio/feature_stream.h"
#include "common/running_quantile.h"
#include "model/coverbal_model.h"

namespace coverbal::model {

class CrfInputStream {
 public:
  // window >= 1 motion frames; throws std::invalid_argument otherwise.
  CrfInputStream(CrfInput input, std::size_t window);
  // Columns of a row: 9, or 10 with the speaking flag.
  int columns() const { return columns_; }
  // Writes the input row of `row` into out[0..columns()).
  void push(const audio::FeatureRow& row, double* out);
  // Forgets the statistics (a new speaker).
  void clear();

 private:
  CrfInput input_;
  int columns_;
  std::size_t window_;
  RunningQuantile log2_f0_, energy_;
  // normalized: the last `window` defined values of each column, their sums
  std::array<std::vector<double>, audio::FeatureTrack::kDims> ring_;
  std::array<std::size_t, audio::FeatureTrack::kDims> head_{}, count_{};
  std::array<double, audio::FeatureTrack::kDims> sum_{}, sum2_{};
};

}  // namespace coverbal::model
