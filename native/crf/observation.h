// SPDX-License-Identifier: GPL-3.0-or-later
// Observation features for the CRF: from raw per-frame speech features x: [T][D] to the unary scores
// U: [T][K] that the chain sees.
//
// A linear model of the raw 9-D features is weak on continuous signals; two expansions make it work:
//   1. per-frame base features b[t]: [B], the concatenation of (each optional)
//        standardised values      (x[t][d] - mean[d]) / scale[d]                                   D values
//        standardised deltas      (x[t][d] - x[t-1][d] - delta_mean[d]) / delta_scale[d], 0 at t=0 D values
//        quantile-bin indicators  one-hot of x[t][d] among `bins` bins whose edges are training
//                                 quantiles (a piecewise-constant non-linear response)        D*bins values
//   2. a context window: label t sees the base features of frames t - lag + o, o = -w..w (clamped to the
//      sequence), each offset with its own weights. lag > 0 looks into the past: speech leads arm motion.
// Unary scores, with state weights W: [F][K], F = 1 + (2w+1) B (row 0 is a per-label bias):
//   U[t][k] = W[0][k] + sum_{i=0}^{2w} sum_b base[clamp(t - lag - w + i)][b] W[1 + i B + b][k]
// The window is applied on the fly (never materialised: an hour at 15 fps would be [54000][F] doubles).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "crf/chain.h"

namespace coverbal::crf {

struct ObservationConfig {
  int context = 2;    // w: window of 2w+1 frames around the (lagged) centre
  int lag = 0;        // frames; label t is centred on features of frame t - lag (may be negative)
  bool values = true;  // standardised raw values
  bool deltas = true;  // standardised first differences
  int bins = 8;       // quantile bins per raw feature (one-hot); 0 = none, otherwise >= 2

  // Throws std::invalid_argument on nonsensical settings (and if no feature kind is enabled).
  void check() const;
};

// An ObservationConfig fitted to training data (standardisation and bin edges). Cheap to copy.
class ObservationMap {
 public:
  ObservationMap() = default;

  // Fits mean/scale, delta mean/scale and quantile bin edges on every frame of `sequences` (each [T][D],
  // same D). Throws std::invalid_argument on empty input, mismatched D or non-finite values.
  static ObservationMap fit(const ObservationConfig& config, const std::vector<Eigen::MatrixXd>& sequences);

  const ObservationConfig& config() const { return config_; }
  Eigen::Index input_dimension() const { return mean_.size(); }  // D
  Eigen::Index base_dimension() const;                            // B
  Eigen::Index window_size() const { return 2 * config_.context + 1; }
  Eigen::Index state_feature_count() const { return 1 + window_size() * base_dimension(); }  // F

  // base: [T][B] from raw: [T][D]. Throws std::invalid_argument on a wrong D or non-finite values.
  Eigen::MatrixXd expand(const Eigen::Ref<const Eigen::MatrixXd>& raw) const;
  // One row of expand (a stream's): raw [D] of the frame, previous [D] of the frame before (nullptr for the first
  // frame: its deltas are 0), base [B]. Throws std::invalid_argument on non-finite values.
  void expand_row(const double* raw, const double* previous, double* base) const;

  // U = window(base) W, see the header comment. base: [T][B], weights: [F][K], unary: resized to [T][K].
  void unary_scores(const Eigen::Ref<const Eigen::MatrixXd>& base, const Eigen::Ref<const Eigen::MatrixXd>& weights,
                    FrameMatrix& unary) const;

  // The unary scores of frame t when only frames 0..newest have arrived (a stream): the window's frames beyond
  // `newest` are taken as frame `newest`, as unary_scores takes those beyond the sequence's end as its last. With
  // newest = T - 1 it is row t of unary_scores (the same terms; the sum's order may differ by rounding).
  // base: [T][B] (rows after newest are not read), weights: [F][K], out: [K]. Needs 0 <= t <= newest < T.
  void unary_at(const Eigen::Ref<const Eigen::MatrixXd>& base, const Eigen::Ref<const Eigen::MatrixXd>& weights,
                Eigen::Index t, Eigen::Index newest, double* out) const;
  // The same from the window's base rows themselves: rows[i] is the base row [B] of offset i = 0..2w (frame
  // t - lag - w + i, clamped as the caller's frames are), for a stream that keeps its rows in a ring.
  void unary_window(const double* const* rows, const Eigen::Ref<const Eigen::MatrixXd>& weights, double* out) const;

  // Adjoint of unary_scores: grad_weights[f][k] += sum_t window(base)[t][f] d_unary[t][k].
  // base: [T][B], d_unary: [T][K], grad_weights: [F][K] (accumulated into, not cleared).
  void accumulate_weight_gradient(const Eigen::Ref<const Eigen::MatrixXd>& base, const FrameMatrix& d_unary,
                                  Eigen::Ref<Eigen::MatrixXd> grad_weights) const;

  // Fitted statistics, exposed for serialisation. mean, scale, delta_mean, delta_scale: [D];
  // bin_edges: [D][bins-1], non-decreasing along each row (value v falls in bin #{edges <= v}).
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& scale() const { return scale_; }
  const Eigen::VectorXd& delta_mean() const { return delta_mean_; }
  const Eigen::VectorXd& delta_scale() const { return delta_scale_; }
  const Eigen::MatrixXd& bin_edges() const { return bin_edges_; }

  // Rebuilds a fitted map from stored statistics; throws std::invalid_argument if shapes disagree.
  static ObservationMap from_statistics(const ObservationConfig& config, Eigen::VectorXd mean, Eigen::VectorXd scale,
                                        Eigen::VectorXd delta_mean, Eigen::VectorXd delta_scale,
                                        Eigen::MatrixXd bin_edges);

 private:
  ObservationConfig config_;
  Eigen::VectorXd mean_, scale_, delta_mean_, delta_scale_;
  Eigen::MatrixXd bin_edges_;
};

}  // namespace coverbal::crf
