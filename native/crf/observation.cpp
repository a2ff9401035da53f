// SPDX-License-Identifier: GPL-3.0-or-later
#include "crf/observation.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace coverbal::crf {

namespace {

void check_finite(const Eigen::Ref<const Eigen::MatrixXd>& raw, const char* what) {
  if (raw.allFinite()) return;
  for (Eigen::Index t = 0; t < raw.rows(); ++t)
    for (Eigen::Index d = 0; d < raw.cols(); ++d)
      if (!std::isfinite(raw(t, d)))
        throw std::invalid_argument(std::string("crf observations: ") + what + " has a non-finite value at frame " +
                                    std::to_string(t) + ", feature " + std::to_string(d));
}

// Rows [0, lo) of a window offset read frame 0, rows [lo, hi) read frame t + offset, rows [hi, T) frame T-1.
struct WindowSpan {
  Eigen::Index lo, hi;
};
WindowSpan window_span(Eigen::Index frames, Eigen::Index offset) {
  return {std::clamp<Eigen::Index>(-offset, 0, frames), std::clamp<Eigen::Index>(frames - offset, 0, frames)};
}

}  // namespace

void ObservationConfig::check() const {
  if (context < 0) throw std::invalid_argument("crf observations: context must be >= 0");
  if (context > 1000) throw std::invalid_argument("crf observations: context above 1000 frames is not sensible");
  if (std::abs(lag) > 1000) throw std::invalid_argument("crf observations: |lag| above 1000 frames is not sensible");
  if (bins < 0 || bins == 1) throw std::invalid_argument("crf observations: bins must be 0 (none) or >= 2");
  if (bins > 256) throw std::invalid_argument("crf observations: more than 256 bins per feature is not sensible");
  if (!values && !deltas && bins == 0)
    throw std::invalid_argument("crf observations: enable at least one of values, deltas, bins");
}

Eigen::Index ObservationMap::base_dimension() const {
  const Eigen::Index d = input_dimension();
  return (config_.values ? d : 0) + (config_.deltas ? d : 0) + d * config_.bins;
}

ObservationMap ObservationMap::fit(const ObservationConfig& config, const std::vector<Eigen::MatrixXd>& sequences) {
  config.check();
  if (sequences.empty()) throw std::invalid_argument("crf observations: no training sequences");
  const Eigen::Index D = sequences.front().cols();
  if (D < 1) throw std::invalid_argument("crf observations: features need at least one column");
  Eigen::Index frames = 0, delta_frames = 0;
  for (const auto& s : sequences) {
    if (s.cols() != D) throw std::invalid_argument("crf observations: sequences have different feature counts");
    check_finite(s, "training features");
    frames += s.rows();
    delta_frames += std::max<Eigen::Index>(0, s.rows() - 1);
  }
  if (frames == 0) throw std::invalid_argument("crf observations: no training frames");

  ObservationMap m;
  m.config_ = config;
  m.mean_ = Eigen::VectorXd::Zero(D);
  m.scale_ = Eigen::VectorXd::Ones(D);
  m.delta_mean_ = Eigen::VectorXd::Zero(D);
  m.delta_scale_ = Eigen::VectorXd::Ones(D);
  m.bin_edges_.resize(D, std::max(0, config.bins - 1));

  std::vector<double> column(static_cast<size_t>(frames)), deltas(static_cast<size_t>(delta_frames));
  for (Eigen::Index d = 0; d < D; ++d) {
    size_t n = 0, nd = 0;
    for (const auto& s : sequences)
      for (Eigen::Index t = 0; t < s.rows(); ++t) {
        column[n++] = s(t, d);
        if (t > 0) deltas[nd++] = s(t, d) - s(t - 1, d);
      }
    auto mean_and_scale = [](const std::vector<double>& v, double& mean, double& scale) {
      if (v.empty()) return;
      double sum = 0;
      for (double x : v) sum += x;
      mean = sum / static_cast<double>(v.size());
      double ss = 0;
      for (double x : v) ss += (x - mean) * (x - mean);
      const double sd = std::sqrt(ss / static_cast<double>(v.size()));
      scale = sd > 1e-12 * std::max(1.0, std::abs(mean)) ? sd : 1.0;  // constant feature: leave unscaled
    };
    mean_and_scale(column, m.mean_[d], m.scale_[d]);
    mean_and_scale(deltas, m.delta_mean_[d], m.delta_scale_[d]);
    if (config.bins > 0) {
      std::sort(column.begin(), column.end());
      for (int i = 1; i < config.bins; ++i) {
        // i-th of `bins` quantiles (lower order statistic): equal-count bins on the training frames
        const size_t idx = std::min(column.size() - 1, static_cast<size_t>(i) * column.size() / config.bins);
        m.bin_edges_(d, i - 1) = column[idx];
      }
    }
  }
  return m;
}

ObservationMap ObservationMap::from_statistics(const ObservationConfig& config, Eigen::VectorXd mean,
                                               Eigen::VectorXd scale, Eigen::VectorXd delta_mean,
                                               Eigen::VectorXd delta_scale, Eigen::MatrixXd bin_edges) {
  config.check();
  const Eigen::Index D = mean.size();
  if (D < 1 || scale.size() != D || delta_mean.size() != D || delta_scale.size() != D)
    throw std::invalid_argument("crf observations: statistics must all be [D] with D >= 1");
  if (bin_edges.rows() != D || bin_edges.cols() != std::max(0, config.bins - 1))
    throw std::invalid_argument("crf observations: bin_edges must be [D][bins-1]");
  if (!mean.allFinite() || !delta_mean.allFinite() || !bin_edges.allFinite() || !(scale.array() > 0).all() ||
      !(delta_scale.array() > 0).all() || !scale.allFinite() || !delta_scale.allFinite())
    throw std::invalid_argument("crf observations: statistics must be finite with positive scales");
  for (Eigen::Index d = 0; d < D; ++d)
    for (Eigen::Index i = 1; i < bin_edges.cols(); ++i)
      if (bin_edges(d, i) < bin_edges(d, i - 1))
        throw std::invalid_argument("crf observations: bin edges must be non-decreasing");
  ObservationMap m;
  m.config_ = config;
  m.mean_ = std::move(mean);
  m.scale_ = std::move(scale);
  m.delta_mean_ = std::move(delta_mean);
  m.delta_scale_ = std::move(delta_scale);
  m.bin_edges_ = std::move(bin_edges);
  return m;
}

Eigen::MatrixXd ObservationMap::expand(const Eigen::Ref<const Eigen::MatrixXd>& raw) const {
  const Eigen::Index D = input_dimension();
  if (D == 0) throw std::invalid_argument("crf observations: map is not fitted");
  if (raw.cols() != D)
    throw std::invalid_argument("crf observations: expected " + std::to_string(D) + " features per frame, got " +
                                std::to_string(raw.cols()));
  check_finite(raw, "features");
  const Eigen::Index T = raw.rows();
  // Row by row (expand_row), so that a stream's rows are these rows.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> rows(T, D), base(T, base_dimension());
  rows = raw;
  for (Eigen::Index t = 0; t < T; ++t)
    expand_row(rows.row(t).data(), t > 0 ? rows.row(t - 1).data() : nullptr, base.row(t).data());
  return base;
}

void ObservationMap::expand_row(const double* raw, const double* previous, double* base) const {
  const Eigen::Index D = input_dimension();
  if (D == 0) throw std::invalid_argument("crf observations: map is not fitted");
  for (Eigen::Index d = 0; d < D; ++d)
    if (!std::isfinite(raw[d])) throw std::invalid_argument("crf observations: features hold a non-finite value");
  std::fill(base, base + base_dimension(), 0.0);
  Eigen::Index col = 0;
  if (config_.values) {
    for (Eigen::Index d = 0; d < D; ++d) base[col + d] = (raw[d] - mean_[d]) / scale_[d];
    col += D;
  }
  if (config_.deltas) {
    if (previous)
      for (Eigen::Index d = 0; d < D; ++d) base[col + d] = (raw[d] - previous[d] - delta_mean_[d]) / delta_scale_[d];
    col += D;
  }
  if (config_.bins > 0) {
    const Eigen::Index edges = bin_edges_.cols();
    for (Eigen::Index d = 0; d < D; ++d) {
      Eigen::Index bin = 0;  // #{edges <= v}, as std::upper_bound over the row counts them
      while (bin < edges && bin_edges_(d, bin) <= raw[d]) ++bin;
      base[col + d * config_.bins + bin] = 1.0;
    }
  }
}

void ObservationMap::unary_scores(const Eigen::Ref<const Eigen::MatrixXd>& base,
                                  const Eigen::Ref<const Eigen::MatrixXd>& weights, FrameMatrix& unary) const {
  const Eigen::Index T = base.rows(), B = base_dimension(), K = weights.cols();
  if (base.cols() != B) throw std::invalid_argument("crf observations: base features have the wrong width");
  if (weights.rows() != state_feature_count())
    throw std::invalid_argument("crf observations: state weights must be [F][K] with F = " +
                                std::to_string(state_feature_count()));
  if (T < 1) throw std::invalid_argument("crf observations: a sequence needs at least one frame");
  unary.resize(T, K);
  unary.rowwise() = weights.row(0);
  Eigen::RowVectorXd edge(K);
  for (Eigen::Index i = 0; i < window_size(); ++i) {
    const Eigen::Index offset = -config_.lag - config_.context + i;
    const auto w = weights.middleRows(1 + i * B, B);
    const WindowSpan s = window_span(T, offset);
    if (s.hi > s.lo) unary.middleRows(s.lo, s.hi - s.lo).noalias() += base.middleRows(s.lo + offset, s.hi - s.lo) * w;
    if (s.lo > 0) {
      edge.noalias() = base.row(0) * w;
      unary.topRows(s.lo).rowwise() += edge;
    }
    if (s.hi < T) {
      edge.noalias() = base.row(T - 1) * w;
      unary.bottomRows(T - s.hi).rowwise() += edge;
    }
  }
}

void ObservationMap::unary_at(const Eigen::Ref<const Eigen::MatrixXd>& base,
                              const Eigen::Ref<const Eigen::MatrixXd>& weights, Eigen::Index t, Eigen::Index newest,
                              double* out) const {
  if (base.cols() != base_dimension()) throw std::invalid_argument("crf observations: base features have the wrong width");
  if (!(0 <= t && t <= newest && newest < base.rows()))
    throw std::invalid_argument("crf observations: unary_at needs 0 <= t <= newest < T");
  Eigen::RowVectorXd row(base_dimension());
  std::vector<Eigen::RowVectorXd> window(static_cast<std::size_t>(window_size()), row);
  std::vector<const double*> rows(static_cast<std::size_t>(window_size()));
  for (Eigen::Index i = 0; i < window_size(); ++i) {
    window[static_cast<std::size_t>(i)] = base.row(std::clamp<Eigen::Index>(t - config_.lag - config_.context + i, 0, newest));
    rows[static_cast<std::size_t>(i)] = window[static_cast<std::size_t>(i)].data();
  }
  unary_window(rows.data(), weights, out);
}

void ObservationMap::unary_window(const double* const* rows, const Eigen::Ref<const Eigen::MatrixXd>& weights,
                                  double* out) const {
  const Eigen::Index B = base_dimension(), K = weights.cols();
  if (weights.rows() != state_feature_count())
    throw std::invalid_argument("crf observations: state weights must be [F][K] with F = " +
                                std::to_string(state_feature_count()));
  Eigen::Map<Eigen::RowVectorXd> u(out, K);
  u = weights.row(0);
  for (Eigen::Index i = 0; i < window_size(); ++i)
    u.noalias() += Eigen::Map<const Eigen::RowVectorXd>(rows[i], B) * weights.middleRows(1 + i * B, B);
}

void ObservationMap::accumulate_weight_gradient(const Eigen::Ref<const Eigen::MatrixXd>& base,
                                                const FrameMatrix& d_unary,
                                                Eigen::Ref<Eigen::MatrixXd> grad_weights) const {
  const Eigen::Index T = base.rows(), B = base_dimension();
  if (base.cols() != B || d_unary.rows() != T || grad_weights.rows() != state_feature_count() ||
      grad_weights.cols() != d_unary.cols())
    throw std::invalid_argument("crf observations: gradient shapes disagree");
  grad_weights.row(0) += d_unary.colwise().sum();
  for (Eigen::Index i = 0; i < window_size(); ++i) {
    const Eigen::Index offset = -config_.lag - config_.context + i;
    auto g = grad_weights.middleRows(1 + i * B, B);
    const WindowSpan s = window_span(T, offset);
    if (s.hi > s.lo)
      g.noalias() += base.middleRows(s.lo + offset, s.hi - s.lo).transpose() * d_unary.middleRows(s.lo, s.hi - s.lo);
    if (s.lo > 0) g.noalias() += base.row(0).transpose() * d_unary.topRows(s.lo).colwise().sum();
    if (s.hi < T) g.noalias() += base.row(T - 1).transpose() * d_unary.bottomRows(T - s.hi).colwise().sum();
  }
}

}  // namespace coverbal::crf
