// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/segments.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coverbal::synth {

void SegmentTable::check() const {
  const long n = static_cast<long>(latent.rows());
  for (std::size_t s = 0; s < segments.size(); ++s) {
    const MotionSegment& seg = segments[s];
    if (seg.length < 1 || seg.start < 0 || static_cast<long>(seg.start) + seg.length > n)
      throw std::invalid_argument("segment table: segment " + std::to_string(s) + " (start " +
                                  std::to_string(seg.start) + ", length " + std::to_string(seg.length) +
                                  ") is empty or outside the " + std::to_string(n) + " latent rows");
    if (seg.label < 0) throw std::invalid_argument("segment table: segment " + std::to_string(s) + " has a negative label");
  }
  if (!latent.allFinite()) throw std::invalid_argument("segment table: latent path has non-finite values");
}

SegmentTable build_segment_table(const Eigen::MatrixXd& latent, const std::vector<int>& frame_labels,
                                 const std::vector<int>& frame_sequence) {
  const std::size_t n = static_cast<std::size_t>(latent.rows());
  if (frame_labels.size() != n || frame_sequence.size() != n)
    throw std::invalid_argument("build_segment_table: need one label and one sequence id per latent row (" +
                                std::to_string(n) + "), got " + std::to_string(frame_labels.size()) + " and " +
                                std::to_string(frame_sequence.size()));
  SegmentTable table;
  table.latent = latent;
  for (std::size_t t = 0; t < n;) {
    if (t > 0 && frame_sequence[t] < frame_sequence[t - 1])
      throw std::invalid_argument("build_segment_table: sequence ids must be non-decreasing");
    std::size_t end = t + 1;
    while (end < n && frame_labels[end] == frame_labels[t] && frame_sequence[end] == frame_sequence[t]) ++end;
    table.segments.push_back({frame_labels[t], frame_sequence[t], static_cast<int>(t), static_cast<int>(end - t)});
    t = end;
  }
  table.check();
  return table;
}

LatentStepStatistics latent_step_statistics(const SegmentTable& table, double quantile) {
  if (!(quantile >= 0 && quantile <= 1)) throw std::invalid_argument("latent_step_statistics: quantile must be in [0, 1]");
  table.check();
  std::vector<double> steps;
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(table.latent.cols());
  long frames = 0;
  for (const MotionSegment& seg : table.segments) {
    for (int t = seg.start; t < seg.start + seg.length; ++t) {
      mean += table.latent.row(t).transpose();
      ++frames;
      if (t + 1 < seg.start + seg.length) steps.push_back((table.latent.row(t + 1) - table.latent.row(t)).squaredNorm());
    }
  }
  LatentStepStatistics stats;
  if (frames > 0) {
    mean /= static_cast<double>(frames);
    double var = 0;
    for (const MotionSegment& seg : table.segments)
      for (int t = seg.start; t < seg.start + seg.length; ++t) var += (table.latent.row(t).transpose() - mean).squaredNorm();
    stats.latent_variance = var / static_cast<double>(frames);
  }
  stats.count = static_cast<long>(steps.size());
  if (steps.empty()) return stats;
  double sum = 0;
  for (double s : steps) sum += s;
  stats.mean_square_step = sum / static_cast<double>(steps.size());
  std::sort(steps.begin(), steps.end());
  const double pos = quantile * static_cast<double>(steps.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, steps.size() - 1);
  stats.quantile_square_step = steps[lo] + (pos - static_cast<double>(lo)) * (steps[hi] - steps[lo]);
  return stats;
}

Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> segment_rows(const SegmentTable& table) {
  Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> s(static_cast<Eigen::Index>(table.segments.size()), 4);
  for (std::size_t i = 0; i < table.segments.size(); ++i) {
    const MotionSegment& g = table.segments[i];
    s.row(static_cast<Eigen::Index>(i)) << g.label, g.sequence, g.start, g.length;
  }
  return s;
}

}  // namespace coverbal::synth
