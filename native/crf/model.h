// SPDX-License-Identifier: GPL-3.0-or-later
// A trained linear-chain CRF: K labels, the fitted observation map, state weights and label-chain weights.
//
//   p(y | x) = exp(s(y, x) - log Z(x)),
//   s(y, x)  = start[y0] + sum_t U[t][y_t] + sum_{t>=1} transition[y_{t-1}][y_t] + end[y_{T-1}],
//   U = unary scores of the expanded observations (crf/observation.h), computed with state_weights: [F][K].
// Nothing here assumes K = 2.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "crf/chain.h"
#include "crf/observation.h"

namespace coverbal::crf {

// Gesture Amount, an artist's control: a documented, monotone shift of the CRF's decision, amount in
// [kGestureAmountMin, kGestureAmountMax]; 0 is the model's own calibration. It is a bias on the label potentials:
// every frame's unary score of label k gets  b * g_k,  g_k = k / (K - 1)  (labels are ordered from rest up in every
// annotation scheme, motion/annotation.h; for gesture / non-gesture g = (0, 1)). The bias is chosen per recording so
// the amount reads the same on any model and any speech, as a move of the expected gesture share
//   e(b) = 1/T sum_t sum_k g_k p_b(y_t = k | x)        (the shifted model's marginals)
// from the model's own e0 = e(0) towards all gesture (amount a > 0: target e0 + a (1 - e0)) or none (a < 0:
// target e0 (1 + a)): b is the root of e(b) = target, found by bisection on [-kGestureAmountMaxBias,
// kGestureAmountMaxBias] (e is increasing in b: de/db = Var_b(sum_t g_{y_t}) / T >= 0; the ends stand for a = +-1).
// Viterbi then decodes the shifted model. Monotone: b grows with the amount (bisection with a fixed bracket and
// count of steps keeps the order of the targets), and the Viterbi path maximises s(y, x) + b sum_t g_{y_t}, so its
// total level (K = 2: its number of gesture frames) never decreases as b grows. The marginals returned are the
// shifted model's. A bias per frame, not a share of frames: the chain still decides where gesture goes.
inline constexpr double kGestureAmountMin = -1.0;
inline constexpr double kGestureAmountMax = 1.0;
inline constexpr double kGestureAmountMaxBias = 30.0;  // nats per frame: beyond any trained potential
inline constexpr int kGestureAmountBisections = 40;    // bracket / 2^40: far below a visible change
// Throws std::invalid_argument naming the range for a non-finite amount or one outside it.
void check_gesture_amount(double amount);
// [K] g_k above (zeros for K = 1).
Eigen::RowVectorXd gesture_levels(int num_labels);
// The bias b of a Gesture Amount for these unary scores [T][K] (the bisection above; 0 for amount 0, K < 2 or T = 0;
// +-kGestureAmountMaxBias at the ends). Offline it runs on a recording's frames; a stream runs it on the frames so
// far (model/stream_labels.h).
double gesture_bias_for(const Eigen::Ref<const FrameMatrix>& unary, double gesture_amount, const ChainWeights& chain,
                        ChainInference& inference);

struct Prediction {
  std::vector<int> labels;     // [T] Viterbi path (most likely label sequence)
  FrameMatrix marginals;       // [T][K] p(y_t = k | x): per-frame confidence
  double log_partition = 0;    // log Z(x)
  double path_log_probability = 0;  // log p(labels | x)
  double gesture_bias = 0;          // b of the Gesture Amount (0 without one)
};

class CrfModel {
 public:
  std::vector<std::string> label_names;  // [K]
  ObservationMap observations;
  Eigen::MatrixXd state_weights;         // [F][K], F = observations.state_feature_count()
  ChainWeights chain;                    // transition [K][K], start/end [K]

  int num_labels() const { return static_cast<int>(label_names.size()); }

  // Throws std::invalid_argument if shapes disagree or weights are non-finite.
  void check() const;

  // U: [T][K] for raw features [T][D].
  FrameMatrix unary_scores(const Eigen::Ref<const Eigen::MatrixXd>& features) const;

  // Viterbi labels and forward-backward marginals for raw features [T][D] (T >= 1). `workspace` may be
  // passed to reuse buffers across calls.
  Prediction predict(const Eigen::Ref<const Eigen::MatrixXd>& features, ChainInference* workspace = nullptr) const;
  // The same with the decision shifted by a Gesture Amount (above; 0 gives predict(features)).
  Prediction predict(const Eigen::Ref<const Eigen::MatrixXd>& features, double gesture_amount,
                     ChainInference* workspace = nullptr) const;
  // The labels a stream would get: the same unary scores (the observation window included, so a live decoder
  // waits for its context frames too) decoded frame by frame with a fixed lag (crf/fixed_lag.h), each frame's
  // label final `lag` frames after it. lag >= T gives predict(features).labels. gesture_bias: b of the Gesture
  // Amount above, in nats per frame, given instead of solved for (a stream has no whole recording to solve on).
  std::vector<int> predict_fixed_lag(const Eigen::Ref<const Eigen::MatrixXd>& features, int lag,
                                     double gesture_bias = 0) const;
  // The decoding step of predict_fixed_lag on given unary scores [T][K] (e.g. a stream's, crf/observation.h
  // unary_at).
  std::vector<int> decode_fixed_lag(FrameMatrix unary, int lag, double gesture_bias = 0) const;
};

}  // namespace coverbal::crf
