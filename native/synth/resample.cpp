// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/resample.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coverbal::synth {

Eigen::VectorXd catmull_rom_at(const Eigen::Ref<const Eigen::MatrixXd>& samples, double u) {
  const Eigen::Index count = samples.rows();
  if (count < 1) throw std::invalid_argument("catmull_rom_at: no samples");
  if (!std::isfinite(u)) throw std::invalid_argument("catmull_rom_at: non-finite position");
  if (count == 1) return samples.row(0).transpose();
  u = std::clamp(u, 0.0, static_cast<double>(count - 1));
  // Span [i, i+1] with local parameter s in [0, 1]; the last sample belongs to the last span (s = 1).
  Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(u)), count - 2);
  const double s = u - static_cast<double>(i);
  const Eigen::VectorXd p1 = samples.row(i).transpose();
  const Eigen::VectorXd p2 = samples.row(i + 1).transpose();
  const Eigen::VectorXd p0 = i > 0 ? Eigen::VectorXd(samples.row(i - 1).transpose()) : Eigen::VectorXd(2 * p1 - p2);
  const Eigen::VectorXd p3 =
      i + 2 < count ? Eigen::VectorXd(samples.row(i + 2).transpose()) : Eigen::VectorXd(2 * p2 - p1);
  // Uniform Catmull-Rom: tangents m1 = (p2 - p0)/2, m2 = (p3 - p1)/2 in Hermite form.
  const double s2 = s * s, s3 = s2 * s;
  return 0.5 * ((2 * p1) + (p2 - p0) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s2 + (3 * p1 - p0 - 3 * p2 + p3) * s3);
}

Eigen::MatrixXd resample_latent(const Eigen::MatrixXd& latent, double fps_in, double fps_out, long frame_count_out) {
  if (!(fps_in > 0) || !(fps_out > 0) || !std::isfinite(fps_in) || !std::isfinite(fps_out))
    throw std::invalid_argument("resample_latent: frame rates must be positive and finite");
  if (frame_count_out < 0) throw std::invalid_argument("resample_latent: negative frame count");
  Eigen::MatrixXd out(frame_count_out, latent.cols());
  if (frame_count_out == 0) return out;
  if (latent.rows() < 1) throw std::invalid_argument("resample_latent: empty latent path");
  const double ratio = fps_in / fps_out;
  for (long j = 0; j < frame_count_out; ++j) out.row(j) = catmull_rom_at(latent, static_cast<double>(j) * ratio);
  return out;
}

long resampled_frame_count(long frame_count_in, double fps_in, double fps_out) {
  if (!(fps_in > 0) || !(fps_out > 0)) throw std::invalid_argument("resampled_frame_count: frame rates must be > 0");
  if (frame_count_in < 0) throw std::invalid_argument("resampled_frame_count: negative frame count");
  return std::lround(static_cast<double>(frame_count_in) * fps_out / fps_in);
}

Eigen::MatrixXd time_warp_clip(const Eigen::MatrixXd& clip, long out_length) {
  if (clip.rows() < 1) throw std::invalid_argument("time_warp_clip: empty clip");
  if (out_length < 1) throw std::invalid_argument("time_warp_clip: out_length must be >= 1");
  if (out_length == clip.rows()) return clip;
  Eigen::MatrixXd out(out_length, clip.cols());
  if (out_length == 1) {
    out.row(0) = clip.row(0);
    return out;
  }
  const double scale = static_cast<double>(clip.rows() - 1) / static_cast<double>(out_length - 1);
  for (long j = 0; j < out_length; ++j) out.row(j) = catmull_rom_at(clip, static_cast<double>(j) * scale);
  out.row(out_length - 1) = clip.row(clip.rows() - 1);  // exact end despite rounding in j * scale
  return out;
}

}  // namespace coverbal::synth
