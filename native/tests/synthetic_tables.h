// SPDX-License-Identifier: GPL-3.0-or-later
// Synthetic segment tables and label tracks for the synthesis tests (synth/synthesize.h, synth/synthesis_stream.h):
// smooth random latent paths, one cluster per label, a stable stand-in for learnt dynamics, and a predictor that counts.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "synth/latent_model.h"
#include "synth/segments.h"
#include "portable_random.h"

namespace coverbal::synth {

// A smooth random latent path of `length` frames around `centre` (small steps, like real motion at 15 fps).
inline void append_smooth_segment(std::vector<Eigen::VectorXd>& rows, const Eigen::VectorXd& centre, int length,
                           std::mt19937_64& rng) {
  coverbal::testing::normal_distribution<double> normal;
  Eigen::VectorXd x = centre, v = Eigen::VectorXd::Zero(centre.size());
  for (int t = 0; t < length; ++t) {
    for (Eigen::Index d = 0; d < v.size(); ++d) v(d) = 0.8 * v(d) + 0.05 * normal(rng);
    x += v;
    rows.push_back(x);
  }
}

inline Eigen::MatrixXd stack(const std::vector<Eigen::VectorXd>& rows) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), rows.empty() ? 0 : rows[0].size());
  for (std::size_t i = 0; i < rows.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  return m;
}

// K labels, `per_label` segments each with random lengths in [min_len, max_len], label l centred at (l, 0).
inline SegmentTable random_table(int labels, int per_label, int min_len, int max_len, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  coverbal::testing::uniform_int_distribution<int> len(min_len, max_len);
  std::vector<Eigen::VectorXd> rows;
  SegmentTable table;
  for (int s = 0; s < per_label; ++s) {
    for (int l = 0; l < labels; ++l) {
      const int n = len(rng);
      table.segments.push_back({l, 0, static_cast<int>(rows.size()), n});
      Eigen::VectorXd c(2);
      c << 0.5 * l, 0.1 * s;
      append_smooth_segment(rows, c, n, rng);
    }
  }
  table.latent = stack(rows);
  return table;
}

inline std::vector<int> random_labels(int frames, int classes, int max_run, std::mt19937_64& rng) {
  coverbal::testing::uniform_int_distribution<int> run(1, max_run), cls(0, classes - 1);
  std::vector<int> labels;
  int current = cls(rng);
  while (static_cast<int>(labels.size()) < frames) {
    const int n = run(rng);
    for (int i = 0; i < n && static_cast<int>(labels.size()) < frames; ++i) labels.push_back(current);
    int next = cls(rng);
    if (classes > 1)
      while (next == current) next = cls(rng);
    current = next;
  }
  return labels;
}

// Damped constant velocity: a stable stand-in for learnt dynamics.
class DampedPredictor final : public LatentPredictor {
 public:
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override { return b + 0.8 * (b - a); }
};

// Counts the predictions it passes on to another predictor.
class CountingPredictor final : public LatentPredictor {
 public:
  explicit CountingPredictor(const LatentPredictor& inner) : inner_(inner) {}
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override {
    ++calls;
    return inner_.predict(a, b);
  }
  mutable long calls = 0;

 private:
  const LatentPredictor& inner_;
};

}  // namespace coverbal::synth
