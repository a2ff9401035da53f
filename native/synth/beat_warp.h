// SPDX-License-Identifier: GPL-3.0-or-later
// Beat-level timing inside a segment: re-time a chosen training segment, modestly and monotonically, so that its
// wrist-speed peaks and stops fall where the speech gets loud and quiet, without changing its length.
//
// Given the segment's wrist speed s [n] (already fitted to the span's n frames) and the span's speech drive
// d [n] (loudness, docs/synthesis.md), find a time map u: {0..n-1} -> [0, n-1] (source frame per output frame):
//
//   minimise   - sum_t z_s(s(u(t))) z_d(d(t - lag))  +  rate_penalty * sum_t |u(t+1) - u(t) - 1| / r
//   subject to u(0) = 0, u(n-1) = n-1,  1 - r <= u(t+1) - u(t) <= 1 + r,  |u(t) - t| <= max_offset
//
// z_s, z_d: z-scores over the span with standard deviation floors (a flat curve stays flat instead of amplifying
// noise); s(u) between frames: linear. The match term is the (unnormalised) correlation of the warped speed with
// the drive. A squared difference would not do: its sum_t z_s(u(t))^2 part rewards dwelling in the segment's slow
// parts whatever the speech says, so a flat drive (a pause) would still warp; with the product a flat drive
// leaves only the rate penalty, and the identity. This is dynamic time warping with a slope constraint, solved exactly by
// dynamic programming with u on a grid of 1/resolution frames: u(t) = k(t) / q, k(t+1) - k(t) in
// {q - a, ..., q + a}, a = floor(r q). Cost O(n * B * (2a + 1)) for a band of B = 2 q max_offset + 1 grid points.
// The rate bound keeps speed changes modest: at r = 0.25 no stretch of the segment plays faster than 1.25x
// or slower than 0.75x.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace coverbal::synth {

struct BeatWarpConfig {
  double max_rate_change = 0.25;  // r
  int resolution = 8;             // q: grid points per frame
  double max_offset_frames = 8;   // how far any output frame may be from its unwarped source frame
  double rate_penalty = 0.1;      // cost of a full-r rate deviation per frame, in z-score product units
  int lag_frames = 1;             // motion follows speech by this many frames (real takes: 0-2)
  double speed_sd_floor = 0.05;   // arm lengths/s
  double drive_sd_floor = 3.0;    // dB
  void check() const;             // throws std::invalid_argument
};

struct BeatWarp {
  std::vector<double> source_time;  // [n] u(t), source frames; 0 and n-1 at the ends; monotone
  double cost = 0;                  // objective of the chosen map
  double identity_cost = 0;         // objective of u(t) = t (the map does no worse by construction)
};

// speed, drive: [n]. n < 3 or a config that allows no warp (r q < 1) gives the identity map.
BeatWarp beat_warp(const Eigen::VectorXd& speed, const Eigen::VectorXd& drive, const BeatWarpConfig& config);

// The objective above for a given map (used by beat_warp and its tests).
double beat_warp_cost(const Eigen::VectorXd& speed, const Eigen::VectorXd& drive, const std::vector<double>& source_time,
                      const BeatWarpConfig& config);

// Rows of path [n][Q] at fractional source times (Catmull-Rom, as time_warp_clip). Returns [source_time.size()][Q].
Eigen::MatrixXd apply_time_map(const Eigen::MatrixXd& path, const std::vector<double>& source_time);

}  // namespace coverbal::synth
