// SPDX-License-Identifier: GPL-3.0-or-later
// The Catmull-Rom resampling of synth/resample.h as a stream: knots (model-rate poses) arrive one at a time, final,
// each with the next knot as planned when it left, and every output frame leaves as soon as the knots around it have
// (frame j sits at knot position u_j = j fps_in / fps_out and leaves with knot ceil(u_j)): an output frame waits
// for the knot after it, nothing more (wait_knots()).
//
// Between knots k-1 and k, with s = u - (k - 1):
//   value(u) = h00(s) y_{k-1} + h10(s) m_{k-1} + h01(s) y_k + h11(s) m_k          (cubic Hermite)
//   m_k = (a_k - y_{k-1}) / 2,   a_k = the knot after k as planned when k left     (m_0 = a_0 - y_0: the ghost knot
//                                                                                     2 y_0 - a_0 of resample.h)
// Each tangent is fixed when its knot leaves, so the output is C1 across every knot even where the plan changed
// after it (a label changed the next pose); where it did not (a_k = y_{k+1}), this is resample_latent() of the knots
// (native/tests/test_synth_spline_stream.cpp).
#pragma once

#include <vector>

#include <Eigen/Core>

namespace coverbal::synth {

class SplineStream {
 public:
  // std::invalid_argument unless dimension >= 1 and both rates are finite and > 0.
  SplineStream(Eigen::Index dimension, double fps_in, double fps_out);
  // Knot k = knots() and the next knot as planned now, both [D]. Appends the output frames that became final to
  // `out`, row-major [n][D], and returns n (their indices follow frames_out() before the call).
  long push(const Eigen::Ref<const Eigen::VectorXd>& knot, const Eigen::Ref<const Eigen::VectorXd>& planned_next,
            std::vector<double>& out);
  long knots() const { return knots_; }
  long frames_out() const { return frames_out_; }
  // Knot position of output frame j (seconds: position / fps_in).
  double position(long j) const { return static_cast<double>(j) * ratio_; }
  // The most an output frame waits, in knots, for the knot it leaves with: max over j of ceil(u_j) - u_j
  // (0 when fps_out divides fps_in; 0.5 at 30 fps from 15; nearly 1 at 29.97 or 24). Whatever delay the knots have,
  // an output frame leaves up to this much later than its own time.
  double wait_knots() const { return wait_; }

 private:
  Eigen::Index D_;
  double ratio_;
  double wait_ = 0;
  long knots_ = 0, frames_out_ = 0;
  Eigen::VectorXd y_prev_, m_prev_, m_;
};

}  // namespace coverbal::synth
