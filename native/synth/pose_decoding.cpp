// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/pose_decoding.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>

#include "synth/resample.h"

namespace coverbal::synth {
namespace {

constexpr Decoding kDecodings[] = {Decoding::kCapture, Decoding::kGpMean};  // the default first

// One-sided neighbour data of a generated run: the captured frame next to it, its residual r and velocity v.
struct Anchor {
  bool present = false;
  Eigen::Index frame = 0;
  Eigen::VectorXd r, v;
};

}  // namespace

const char* decoding_name(Decoding decoding) {
  switch (decoding) {
    case Decoding::kCapture: return "capture";
    case Decoding::kGpMean: return "gp-mean";
  }
  return "?";
}

const std::vector<Decoding>& all_decodings() {
  static const std::vector<Decoding> all(std::begin(kDecodings), std::end(kDecodings));
  return all;
}

std::string decoding_names(const char* separator) {
  std::string out;
  for (Decoding d : kDecodings) out += (out.empty() ? "" : separator) + std::string(decoding_name(d));
  return out;
}

Decoding parse_decoding(const std::string& name) {
  for (Decoding d : kDecodings)
    if (name == decoding_name(d)) return d;
  throw std::invalid_argument("unknown decoding '" + name + "' (" + decoding_names() + ")");
}

void CaptureData::check() const {
  if (!poses || !sequence_lengths || poses->size() == 0) throw std::invalid_argument("capture decoding: no training poses");
  long total = 0;
  for (int n : *sequence_lengths) {
    if (n < 1) throw std::invalid_argument("capture decoding: a take of length < 1");
    total += n;
  }
  if (total != poses->rows()) throw std::invalid_argument("capture decoding: take lengths do not sum to the poses' rows");
  if (!poses->allFinite()) throw std::invalid_argument("capture decoding: training poses are not finite");
}

double transition_shape_weight(double span_frames, double fps) {
  if (!(fps > 0)) return 1.0;
  return std::clamp(span_frames / (kTransitionShapeSpanSeconds * fps), 0.0, 1.0);
}

Eigen::MatrixXd join_generated_runs(const Eigen::MatrixXd& mean, const Eigen::MatrixXd& known_poses,
                                    const std::vector<bool>& known, double fps) {
  const Eigen::Index T = mean.rows(), D = mean.cols();
  if (known_poses.rows() != T || known_poses.cols() != D || static_cast<Eigen::Index>(known.size()) != T)
    throw std::invalid_argument("join_generated_runs: mean is " + std::to_string(T) + "x" + std::to_string(D) +
                                ", known poses " + std::to_string(known_poses.rows()) + "x" +
                                std::to_string(known_poses.cols()) + ", mask " + std::to_string(known.size()));
  Eigen::MatrixXd poses = known_poses;
  auto anchor_at = [&](Eigen::Index frame, Eigen::Index neighbour) {
    Anchor an;
    if (frame < 0 || frame >= T || !known[static_cast<std::size_t>(frame)]) return an;
    an.present = true;
    an.frame = frame;
    an.r = (known_poses.row(frame) - mean.row(frame)).transpose();
    an.v = Eigen::VectorXd::Zero(D);
    if (neighbour >= 0 && neighbour < T && known[static_cast<std::size_t>(neighbour)]) {
      const Eigen::VectorXd rn = (known_poses.row(neighbour) - mean.row(neighbour)).transpose();
      an.v = neighbour < frame ? Eigen::VectorXd(an.r - rn) : Eigen::VectorXd(rn - an.r);
    }
    return an;
  };

  for (Eigen::Index t = 0; t < T;) {
    if (known[static_cast<std::size_t>(t)]) {
      ++t;
      continue;
    }
    Eigen::Index end = t;  // generated run [t, end)
    while (end < T && !known[static_cast<std::size_t>(end)]) ++end;
    Anchor left = anchor_at(t - 1, t - 2), right = anchor_at(end, end + 1);
    if (!left.present && !right.present) {  // nothing known at all: the GP mean as it is
      poses.middleRows(t, end - t) = mean.middleRows(t, end - t);
      t = end;
      continue;
    }
    const bool both_sides = left.present && right.present;
    if (!left.present) {
      left = right;
      left.frame = t - 1;
      left.v.setZero();
    }
    if (!right.present) {
      right = left;
      right.frame = end;
      right.v.setZero();
    }
    const double d = static_cast<double>(right.frame - left.frame);
    const Eigen::VectorXd m = (right.r - left.r) / d;
    const Eigen::VectorXd dv_left = left.v - m, dv_right = right.v - m;
    auto g = [](double tau) { return 2 * (1 - std::exp2(-tau)); };
    for (Eigen::Index k = t; k < end; ++k) {
      const double tau = static_cast<double>(k - left.frame);
      const double u = tau / d;
      const double s = u * u * (3 - 2 * u);
      poses.row(k) = mean.row(k) + (left.r + m * tau + dv_left * (g(tau) * (1 - s)) - dv_right * (g(d - tau) * s)).transpose();
    }
    const double w = both_sides ? transition_shape_weight(d, fps) : 1.0;
    if (w < 1) {  // the blend with the Hermite of the captured poses (one-frame velocities, 0 where not captured)
      const Eigen::Index a = left.frame, b = right.frame;
      auto velocity = [&](Eigen::Index from, Eigen::Index to) -> Eigen::RowVectorXd {
        if (from < 0 || to < 0 || from >= T || to >= T || !known[static_cast<std::size_t>(from)] ||
            !known[static_cast<std::size_t>(to)])
          return Eigen::RowVectorXd::Zero(D);
        return known_poses.row(to) - known_poses.row(from);
      };
      const Eigen::RowVectorXd ya = known_poses.row(a), yb = known_poses.row(b);
      const Eigen::RowVectorXd ma = velocity(a - 1, a) * d, mb = velocity(b, b + 1) * d;
      for (Eigen::Index k = t; k < end; ++k) {
        const HermiteWeights h = hermite_weights(static_cast<double>(k - a) / d);
        poses.row(k) = (1 - w) * (h.h00 * ya + h.h10 * ma + h.h01 * yb + h.h11 * mb) + w * poses.row(k);
      }
    }
    t = end;
  }
  return poses;
}

Eigen::MatrixXd capture_poses(const PoseDecoder& decoder, const SynthesisResult& result, const CaptureData& capture) {
  const Eigen::Index T = result.latent.rows();
  if (result.source.size() != T)
    throw std::invalid_argument("capture decoding: source has " + std::to_string(result.source.size()) + " frames for " +
                                std::to_string(T) + " latent frames");
  capture.check();
  const Eigen::MatrixXd& Y = *capture.poses;
  const Eigen::Index N = Y.rows(), D = Y.cols();
  // Take of every training row: [start, end) row ranges.
  std::vector<Eigen::Index> take_start;
  Eigen::Index row = 0;
  for (int n : *capture.sequence_lengths) {
    take_start.push_back(row);
    row += n;
  }
  take_start.push_back(N);

  const Eigen::MatrixXd mean = decoder.decode(result.latent);
  if (mean.rows() != T || mean.cols() != D)
    throw std::invalid_argument("capture decoding: the decoder returned " + std::to_string(mean.rows()) + "x" +
                                std::to_string(mean.cols()) + " poses for " + std::to_string(T) + " frames of " +
                                std::to_string(D));
  Eigen::MatrixXd poses = Eigen::MatrixXd::Zero(T, D);  // rows of generated frames are ignored by the join
  std::vector<bool> captured(static_cast<std::size_t>(T), false);
  for (Eigen::Index t = 0; t < T; ++t) {
    const double s = result.source(t);
    if (!std::isfinite(s)) continue;
    if (s < 0 || s > static_cast<double>(N - 1))
      throw std::invalid_argument("capture decoding: frame " + std::to_string(t) + " plays training row " +
                                  std::to_string(s) + " of " + std::to_string(N));
    // The take holding row floor(s); a fraction past a take's last row stays on it (the spline clamps).
    const Eigen::Index r0 = static_cast<Eigen::Index>(std::floor(s));
    const auto it = std::upper_bound(take_start.begin(), take_start.end(), r0);
    const Eigen::Index a = *(it - 1), b = *it;
    const double nearest = std::round(s);
    if (std::abs(s - nearest) < 1e-9)  // a whole row: the captured pose itself, bit for bit
      poses.row(t) = Y.row(static_cast<Eigen::Index>(nearest));
    else
      poses.row(t) = catmull_rom_at(Y.middleRows(a, b - a), s - static_cast<double>(a)).transpose();
    captured[static_cast<std::size_t>(t)] = true;
  }

  return join_generated_runs(mean, poses, captured, capture.fps);
}

Eigen::MatrixXd decode_synthesis(const PoseDecoder& decoder, const SynthesisResult& result, Decoding decoding,
                                 const CaptureData& capture, double fps_in, double fps_out, long frame_count_out) {
  switch (decoding) {
    case Decoding::kGpMean:
      return decode_resampled(decoder, result.latent, fps_in, fps_out, frame_count_out);
    case Decoding::kCapture:
      if (capture.fps > 0 && std::abs(capture.fps - fps_in) > 1e-9 * fps_in)
        throw std::invalid_argument("decode_synthesis: the capture is at " + std::to_string(capture.fps) +
                                    " fps, the synthesis at " + std::to_string(fps_in));
      return resample_latent(capture_poses(decoder, result, capture), fps_in, fps_out, frame_count_out);
  }
  throw std::invalid_argument("decode_synthesis: unknown decoding");
}

}  // namespace coverbal::synth
