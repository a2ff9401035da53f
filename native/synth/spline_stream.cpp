// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/spline_stream.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "synth/resample.h"

namespace coverbal::synth {

SplineStream::SplineStream(Eigen::Index dimension, double fps_in, double fps_out) : D_(dimension) {
  if (dimension < 1) throw std::invalid_argument("spline stream: dimension must be >= 1");
  if (!(fps_in > 0) || !(fps_out > 0) || !std::isfinite(fps_in) || !std::isfinite(fps_out))
    throw std::invalid_argument("spline stream: frame rates must be positive and finite");
  ratio_ = fps_in / fps_out;
  // The phases u_j - floor(u_j) repeat with the rates' common period; 100000 frames cover every rate in use (29.97
  // from 15 repeats after 2000) and come within 1e-5 knots of the supremum of any other.
  for (long j = 0; j < 100000; ++j) {
    const double u = position(j);
    wait_ = std::max(wait_, std::ceil(u - 1e-9) - u);
  }
  y_prev_ = m_prev_ = m_ = Eigen::VectorXd::Zero(D_);
}

long SplineStream::push(const Eigen::Ref<const Eigen::VectorXd>& knot,
                        const Eigen::Ref<const Eigen::VectorXd>& planned_next, std::vector<double>& out) {
  if (knot.size() != D_ || planned_next.size() != D_)
    throw std::invalid_argument("spline stream: knots of " + std::to_string(knot.size()) + " and " +
                                std::to_string(planned_next.size()) + " values, expected " + std::to_string(D_));
  const long k = knots_;
  if (k == 0)
    m_ = planned_next - knot;
  else
    m_ = 0.5 * (planned_next - y_prev_);
  long n = 0;
  // Frames at positions <= k (a rounding slack so that a frame exactly on a knot leaves with it).
  for (; position(frames_out_) <= static_cast<double>(k) + 1e-9; ++frames_out_, ++n) {
    if (k == 0) {
      out.insert(out.end(), knot.data(), knot.data() + D_);
      continue;
    }
    const double s = std::clamp(position(frames_out_) - static_cast<double>(k - 1), 0.0, 1.0);
    const HermiteWeights h = hermite_weights(s);
    for (Eigen::Index d = 0; d < D_; ++d)
      out.push_back(h.h00 * y_prev_(d) + h.h10 * m_prev_(d) + h.h01 * knot(d) + h.h11 * m_(d));
  }
  y_prev_ = knot;
  m_prev_.swap(m_);
  ++knots_;
  return n;
}

}  // namespace coverbal::synth
