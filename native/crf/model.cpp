// SPDX-License-Identifier: GPL-3.0-or-later
#include "crf/model.h"

#include "crf/fixed_lag.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

namespace coverbal::crf {

void CrfModel::check() const {
  const int K = num_labels();
  if (K < 1) throw std::invalid_argument("crf model: no labels");
  if (observations.input_dimension() < 1) throw std::invalid_argument("crf model: observation map is not fitted");
  if (state_weights.rows() != observations.state_feature_count() || state_weights.cols() != K)
    throw std::invalid_argument("crf model: state_weights must be [" + std::to_string(observations.state_feature_count()) +
                                "][" + std::to_string(K) + "]");
  chain.check();
  if (chain.num_labels() != K) throw std::invalid_argument("crf model: chain weights have the wrong label count");
  if (!state_weights.allFinite() || !chain.transition.allFinite() || !chain.start.allFinite() ||
      !chain.end.allFinite())
    throw std::invalid_argument("crf model: non-finite weights");
}

FrameMatrix CrfModel::unary_scores(const Eigen::Ref<const Eigen::MatrixXd>& features) const {
  check();
  FrameMatrix unary;
  observations.unary_scores(observations.expand(features), state_weights, unary);
  return unary;
}

void check_gesture_amount(double amount) {
  if (!std::isfinite(amount) || amount < kGestureAmountMin || amount > kGestureAmountMax) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "gesture amount must be a number from %g to %g (0: the model's own), got %g",
                  kGestureAmountMin, kGestureAmountMax, amount);
    throw std::invalid_argument(buf);
  }
}

Eigen::RowVectorXd gesture_levels(int num_labels) {
  Eigen::RowVectorXd g = Eigen::RowVectorXd::Zero(std::max(num_labels, 0));
  for (int k = 1; k < num_labels; ++k) g(k) = static_cast<double>(k) / (num_labels - 1);
  return g;
}

namespace {
// e(b): the mean level of the marginals with bias b; `shifted` and `marginals` are preallocated [T][K].
double expected_level(const FrameMatrix& unary, const Eigen::RowVectorXd& g, double b, const ChainWeights& chain,
                      ChainInference& inference, FrameMatrix& shifted, FrameMatrix& marginals) {
  shifted = unary;
  shifted.rowwise() += b * g;
  inference.forward_backward(shifted, chain);
  inference.marginals(marginals);
  return (marginals * g.transpose()).mean();
}
}  // namespace

Prediction CrfModel::predict(const Eigen::Ref<const Eigen::MatrixXd>& features, ChainInference* workspace) const {
  return predict(features, 0.0, workspace);
}

double gesture_bias_for(const Eigen::Ref<const FrameMatrix>& unary, double gesture_amount, const ChainWeights& chain,
                        ChainInference& inference) {
  check_gesture_amount(gesture_amount);
  const int K = static_cast<int>(unary.cols());
  if (gesture_amount == 0 || K < 2 || unary.rows() == 0) return 0;
  if (gesture_amount >= kGestureAmountMax) return kGestureAmountMaxBias;
  if (gesture_amount <= kGestureAmountMin) return -kGestureAmountMaxBias;
  const Eigen::RowVectorXd g = gesture_levels(K);
  const FrameMatrix base = unary;
  FrameMatrix shifted(unary.rows(), K), marginals(unary.rows(), K);
  const double e0 = expected_level(base, g, 0, chain, inference, shifted, marginals);
  const double target = gesture_amount > 0 ? e0 + gesture_amount * (1 - e0) : e0 * (1 + gesture_amount);
  double lo = -kGestureAmountMaxBias, hi = kGestureAmountMaxBias;
  if (gesture_amount > 0) lo = 0; else hi = 0;
  for (int i = 0; i < kGestureAmountBisections; ++i) {
    const double mid = 0.5 * (lo + hi);
    (expected_level(base, g, mid, chain, inference, shifted, marginals) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

Prediction CrfModel::predict(const Eigen::Ref<const Eigen::MatrixXd>& features, double gesture_amount,
                             ChainInference* workspace) const {
  check_gesture_amount(gesture_amount);
  ChainInference local;
  ChainInference& inference = workspace ? *workspace : local;
  FrameMatrix unary = unary_scores(features);
  const double b = num_labels() > 1 ? gesture_bias_for(unary, gesture_amount, chain, inference) : 0.0;
  if (b != 0) unary.rowwise() += b * gesture_levels(num_labels());
  Prediction p;
  const double best = inference.viterbi(unary, chain, p.labels);
  p.log_partition = inference.forward_backward(unary, chain);
  inference.marginals(p.marginals);
  p.path_log_probability = best - p.log_partition;
  p.gesture_bias = b;
  return p;
}

std::vector<int> CrfModel::predict_fixed_lag(const Eigen::Ref<const Eigen::MatrixXd>& features, int lag,
                                             double gesture_bias) const {
  return decode_fixed_lag(unary_scores(features), lag, gesture_bias);
}

std::vector<int> CrfModel::decode_fixed_lag(FrameMatrix unary, int lag, double gesture_bias) const {
  if (!std::isfinite(gesture_bias)) throw std::invalid_argument("fixed-lag decoding: the gesture bias is not finite");
  if (unary.cols() != num_labels()) throw std::invalid_argument("decode_fixed_lag: unary scores must be [T][K]");
  if (gesture_bias != 0 && num_labels() > 1) unary.rowwise() += gesture_bias * gesture_levels(num_labels());
  // A lag beyond the recording decides nothing before finish() either: the same labels with memory bounded by T.
  FixedLagViterbi decoder(chain, static_cast<int>(std::min<Eigen::Index>(lag, unary.rows())));
  std::vector<int> labels;
  labels.reserve(static_cast<std::size_t>(unary.rows()));
  int label = 0;
  for (Eigen::Index t = 0; t < unary.rows(); ++t)
    if (decoder.push(unary.row(t).data(), &label)) labels.push_back(label);
  decoder.finish(labels);
  return labels;
}

}  // namespace coverbal::crf
