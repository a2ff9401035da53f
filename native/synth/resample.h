// SPDX-License-Identifier: GPL-3.0-or-later
// Smooth resampling of latent paths in time: the GPDM runs at its own rate (15 fps); the output goes to
// 24/25/30/50/60 fps or NTSC rates such as 29.97 (30000/1001). Resampling the low-dimensional latent path
// with a cubic and then decoding gives poses without visible steps (decoding at 15 fps and holding poses
// would step; linear interpolation would kink the velocity at every source frame).
//
// Interpolant: uniform Catmull-Rom spline through the samples (C1, local, passes through every sample,
// reproduces straight lines exactly). Beyond the ends a ghost sample is extrapolated linearly
// (p_{-1} = 2 p_0 - p_1, p_S = 2 p_{S-1} - p_{S-2}) so the first and last spans are cubic too.
// Frame j of a track at rate r sits at time j / r seconds.
#pragma once

#include <Eigen/Core>

namespace coverbal::synth {

// The cubic Hermite basis at s in [0, 1]: the curve from p0 to p1 with tangents m0, m1 (per unit s) is
// h00 p0 + h10 m0 + h01 p1 + h11 m1.
struct HermiteWeights {
  double h00, h10, h01, h11;
};
inline HermiteWeights hermite_weights(double s) {
  const double s2 = s * s, s3 = s2 * s;
  return {2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2};
}

// Value of the Catmull-Rom spline through the rows of samples [S][Q] at fractional row index u
// (clamped to [0, S-1]). Returns [Q]. S >= 1 (S = 1 gives that row).
Eigen::VectorXd catmull_rom_at(const Eigen::Ref<const Eigen::MatrixXd>& samples, double u);

// Resamples latent [T][Q] sampled at fps_in to frame_count_out frames at fps_out: output row j is the spline
// at input index j * fps_in / fps_out (held at the last input frame past the end). T >= 1 unless
// frame_count_out == 0.
Eigen::MatrixXd resample_latent(const Eigen::MatrixXd& latent, double fps_in, double fps_out, long frame_count_out);

// Frames at fps_out that cover the same duration as frame_count_in frames at fps_in: round(T fps_out / fps_in).
long resampled_frame_count(long frame_count_in, double fps_in, double fps_out);

// Time-warps a clip [S][Q] to out_length frames keeping both endpoints: output row j is the spline at
// j (S-1) / (out_length-1). Used to stretch or squeeze a training segment to fit a label run.
Eigen::MatrixXd time_warp_clip(const Eigen::MatrixXd& clip, long out_length);

}  // namespace coverbal::synth
