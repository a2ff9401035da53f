// SPDX-License-Identifier: GPL-3.0-or-later
// The GPDM's second-order GP predictors and its GP mean as synthesis' interfaces (synth/latent_model.h), for the
// offline generation (model/generation.h) and the stream (stream/session.h).
#pragma once

#include <Eigen/Core>

#include "learn/gp/gpdm.h"
#include "learn/gp/latent_predictor.h"
#include "synth/latent_model.h"

namespace coverbal::model {

class GpdmPredictor final : public synth::LatentPredictor {
 public:
  explicit GpdmPredictor(const gp::SecondOrderPredictor& p) : p_(p) {}
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override { return p_.predict(a, b); }

 private:
  const gp::SecondOrderPredictor& p_;
};

class GpdmDecoder final : public synth::PoseDecoder {
 public:
  explicit GpdmDecoder(const gp::GpdmModel& g) : g_(g) {}
  Eigen::MatrixXd decode(const Eigen::MatrixXd& X) const override { return g_.predict_mean(X); }

 private:
  const gp::GpdmModel& g_;
};

}  // namespace coverbal::model
