// SPDX-License-Identifier: GPL-3.0-or-later
// The table of training motion segments that synthesis picks from, and the statistics of their latent paths.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace coverbal::synth {

// One run of equal labels in the training motion. `start` is a row of SegmentTable::latent (a global row over
// all training sequences, in training order), so the segment's latent path is latent.middleRows(start, length).
struct MotionSegment {
  int label = 0;     // 0..K-1 (any K)
  int sequence = 0;  // which training take it comes from (informational; segments never span two takes)
  int start = 0;     // first row in SegmentTable::latent
  int length = 0;    // frames, >= 1
};

struct SegmentTable {
  Eigen::MatrixXd latent;               // X: [N][Q], latent path of all training frames, rows in training order
  std::vector<MotionSegment> segments;  // in training order

  // Throws std::invalid_argument if a segment is empty, negative, or reaches outside latent.
  void check() const;
  int dimension() const { return static_cast<int>(latent.cols()); }
};

// Builds the table from per-frame training labels: each maximal run of equal labels inside one sequence is a
// segment. frame_labels, frame_sequence: [N] (frame_sequence non-decreasing: takes are concatenated).
SegmentTable build_segment_table(const Eigen::MatrixXd& latent, const std::vector<int>& frame_labels,
                                 const std::vector<int>& frame_sequence);

// Squared latent steps s_t = |x_{t+1} - x_t|^2 between consecutive frames inside each segment (never across a
// segment or take boundary).
struct LatentStepStatistics {
  long count = 0;                  // number of steps
  double mean_square_step = 0;     // mean of s_t
  double quantile_square_step = 0; // the requested quantile of s_t (linear interpolation between order statistics)
  double latent_variance = 0;      // mean over the segment frames of |x - mean|^2 (scale of the latent space)
};

// The segments as rows (label, sequence, start, length): [S][4] (the Python form of a table).
Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> segment_rows(const SegmentTable& table);

// quantile in [0, 1]. A table whose segments are all 1 frame long has count = 0 and zero step statistics.
LatentStepStatistics latent_step_statistics(const SegmentTable& table, double quantile);

}  // namespace coverbal::synth
