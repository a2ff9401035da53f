// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/beat_warp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "synth/resample.h"

namespace coverbal::synth {

void BeatWarpConfig::check() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("beat warp config: ") + what);
  };
  require(std::isfinite(max_rate_change) && max_rate_change >= 0 && max_rate_change < 1, "max_rate_change must be in [0, 1)");
  require(resolution >= 1 && resolution <= 64, "resolution must be in [1, 64]");
  require(std::isfinite(max_offset_frames) && max_offset_frames >= 0, "max_offset_frames must be >= 0");
  require(std::isfinite(rate_penalty) && rate_penalty >= 0, "rate_penalty must be >= 0");
  require(lag_frames >= 0, "lag_frames must be >= 0");
  require(std::isfinite(speed_sd_floor) && speed_sd_floor > 0, "speed_sd_floor must be > 0");
  require(std::isfinite(drive_sd_floor) && drive_sd_floor > 0, "drive_sd_floor must be > 0");
}

namespace {

Eigen::VectorXd zscore(const Eigen::VectorXd& x, double sd_floor) {
  const double mean = x.mean();
  const double sd = std::sqrt((x.array() - mean).square().mean());
  return (x.array() - mean) / std::max(sd, sd_floor);
}

// z-scored speed at fractional frame u (linear between frames).
double at(const Eigen::VectorXd& z, double u) {
  const Eigen::Index n = z.size();
  u = std::clamp(u, 0.0, static_cast<double>(n - 1));
  const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), n - 2);
  const double w = u - static_cast<double>(i);
  return (1 - w) * z(i) + w * z(i + 1);
}

// The drive each output frame is matched to: lag frames earlier (held at the start).
Eigen::VectorXd lagged(const Eigen::VectorXd& zd, int lag) {
  Eigen::VectorXd out(zd.size());
  for (Eigen::Index t = 0; t < zd.size(); ++t) out(t) = zd(std::max<Eigen::Index>(t - lag, 0));
  return out;
}

}  // namespace

double beat_warp_cost(const Eigen::VectorXd& speed, const Eigen::VectorXd& drive, const std::vector<double>& source_time,
                      const BeatWarpConfig& config) {
  if (speed.size() != drive.size() || static_cast<size_t>(speed.size()) != source_time.size())
    throw std::invalid_argument("beat_warp_cost: speed, drive and source_time must have the same length");
  if (speed.size() < 2) return 0;
  const Eigen::VectorXd zs = zscore(speed, config.speed_sd_floor);
  const Eigen::VectorXd zd = lagged(zscore(drive, config.drive_sd_floor), config.lag_frames);
  const double r = config.max_rate_change > 0 ? config.max_rate_change : 1.0;
  double cost = 0;
  for (size_t t = 0; t < source_time.size(); ++t) {
    cost -= at(zs, source_time[t]) * zd(static_cast<Eigen::Index>(t));
    if (t + 1 < source_time.size()) cost += config.rate_penalty * std::abs(source_time[t + 1] - source_time[t] - 1) / r;
  }
  return cost;
}

BeatWarp beat_warp(const Eigen::VectorXd& speed, const Eigen::VectorXd& drive, const BeatWarpConfig& config) {
  config.check();
  if (speed.size() != drive.size()) throw std::invalid_argument("beat_warp: speed and drive must have the same length");
  const int n = static_cast<int>(speed.size());
  BeatWarp out;
  out.source_time.resize(static_cast<size_t>(n));
  for (int t = 0; t < n; ++t) out.source_time[static_cast<size_t>(t)] = t;
  const int q = config.resolution;
  const int a = static_cast<int>(std::floor(config.max_rate_change * q + 1e-9));
  const int band = static_cast<int>(std::floor(config.max_offset_frames * q + 1e-9));  // grid points either side
  if (n < 3 || a < 1 || band < 1) {
    if (n >= 2) out.cost = out.identity_cost = beat_warp_cost(speed, drive, out.source_time, config);
    return out;
  }
  const Eigen::VectorXd zs = zscore(speed, config.speed_sd_floor);
  const Eigen::VectorXd zd = lagged(zscore(drive, config.drive_sd_floor), config.lag_frames);
  const double r = config.max_rate_change;
  const long last = static_cast<long>(q) * (n - 1);  // grid index of the last source frame
  const int width = 2 * band + 1;                     // band cells per output frame: k = q t + (c - band)
  const double inf = std::numeric_limits<double>::infinity();
  // Step costs depend only on the step size; precompute.
  std::vector<double> step_cost(static_cast<size_t>(2 * a + 1));
  for (int s = -a; s <= a; ++s)
    step_cost[static_cast<size_t>(s + a)] = config.rate_penalty * std::abs(static_cast<double>(s) / q) / r;
  std::vector<double> prev(static_cast<size_t>(width), inf), cur(static_cast<size_t>(width), inf);
  std::vector<signed char> from(static_cast<size_t>(n) * static_cast<size_t>(width), 0);  // step - q per cell
  auto grid = [&](int t, int c) { return static_cast<long>(q) * t + (c - band); };
  auto feasible = [&](long k) { return k >= 0 && k <= last; };
  // t = 0: only k = 0.
  prev[static_cast<size_t>(band)] = -zs(0) * zd(0);
  for (int t = 1; t < n; ++t) {
    std::fill(cur.begin(), cur.end(), inf);
    for (int c = 0; c < width; ++c) {
      const long k = grid(t, c);
      if (!feasible(k)) continue;
      // Reaching the end needs k_end - k within the remaining steps' rate bounds.
      const long remaining = n - 1 - t;
      if (last - k < remaining * (q - a) || last - k > remaining * (q + a)) continue;
      double best = inf;
      int best_step = 0;
      for (int s = -a; s <= a; ++s) {
        // previous k' = k - (q + s) -> previous cell c' = c + s... in band coordinates: k' - q (t-1) + band
        const int pc = c - s;
        if (pc < 0 || pc >= width) continue;
        const double v = prev[static_cast<size_t>(pc)];
        if (v == inf) continue;
        const double total = v + step_cost[static_cast<size_t>(s + a)];
        if (total < best) {
          best = total;
          best_step = s;
        }
      }
      if (best == inf) continue;
      cur[static_cast<size_t>(c)] = best - at(zs, static_cast<double>(k) / q) * zd(t);
      from[static_cast<size_t>(t) * static_cast<size_t>(width) + static_cast<size_t>(c)] = static_cast<signed char>(best_step);
    }
    std::swap(prev, cur);
  }
  const int end_cell = static_cast<int>(last - static_cast<long>(q) * (n - 1)) + band;  // = band
  out.cost = prev[static_cast<size_t>(end_cell)];
  out.identity_cost = beat_warp_cost(speed, drive, out.source_time, config);
  if (!(out.cost <= out.identity_cost)) {  // the identity is on the grid: only rounding can get here
    out.cost = out.identity_cost;
    return out;
  }
  int c = end_cell;
  for (int t = n - 1; t >= 0; --t) {
    out.source_time[static_cast<size_t>(t)] = static_cast<double>(grid(t, c)) / q;
    if (t > 0) c -= from[static_cast<size_t>(t) * static_cast<size_t>(width) + static_cast<size_t>(c)];
  }
  out.source_time.front() = 0;
  out.source_time.back() = n - 1;
  return out;
}

Eigen::MatrixXd apply_time_map(const Eigen::MatrixXd& path, const std::vector<double>& source_time) {
  if (path.rows() < 1) throw std::invalid_argument("apply_time_map: empty path");
  Eigen::MatrixXd out(static_cast<Eigen::Index>(source_time.size()), path.cols());
  for (size_t t = 0; t < source_time.size(); ++t) {
    const double u = source_time[t];
    const double nearest = std::round(u);
    // Integer times give the sample exactly (the spline passes through it, but rounding would blur that).
    out.row(static_cast<Eigen::Index>(t)) = std::abs(u - nearest) < 1e-12
                                                ? Eigen::VectorXd(path.row(static_cast<Eigen::Index>(std::clamp(nearest, 0.0, static_cast<double>(path.rows() - 1)))).transpose())
                                                : catmull_rom_at(path, u);
  }
  return out;
}

}  // namespace coverbal::synth
