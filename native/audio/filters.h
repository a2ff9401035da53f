// SPDX-License-Identifier: GPL-3.0-or-later
// Filters of the augmentation's degradations (audio/augment.h): 4th-order Butterworth high/low-pass as two biquads,
// first-order shelf sections (coloured noise), and FFT overlap-add convolution (rooms). Signals are plain sample
// vectors at `rate` Hz.
#pragma once

#include <vector>

namespace coverbal::audio {

// A biquad section (direct form I), coefficients normalised by a0.
struct Biquad {
  double b0, b1, b2, a1, a2;
  void run(std::vector<double>& x) const {
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (double& v : x) {
      const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = v;
      y2 = y1;
      y1 = y;
      v = y;
    }
  }
};

// Butterworth sections of 4th order: two biquads with Q = 1 / (2 cos(pi/8)), 1 / (2 cos(3 pi/8)) (bilinear,
// prewarped at the edge frequency).
std::vector<Biquad> butterworth4(double f, double rate, bool high_pass);

// First-order shelf section from an analog pole/zero pair (rad/s) by the prewarped bilinear transform.
struct FirstOrder {
  double b0, b1, a1;
  FirstOrder(double pole_hz, double zero_hz, double rate);
};

// y[t] = sum_k h[k] x[t-k] for t in [0, n) (FFT overlap-add).
std::vector<float> convolve(const std::vector<float>& x, const std::vector<float>& h);

}  // namespace coverbal::audio
