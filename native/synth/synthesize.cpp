// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/synthesize.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

#include "common/error.h"
#include "synth/beat_warp.h"
#include "synth/resample.h"

namespace coverbal::synth {

void SynthesisConfig::check() const {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("synthesis config: ") + what);
  };
  require(distance_weight >= 0 && std::isfinite(distance_weight), "distance_weight must be >= 0");
  require(length_weight >= 0 && std::isfinite(length_weight), "length_weight must be >= 0");
  require(repeat_penalty >= 0 && std::isfinite(repeat_penalty), "repeat_penalty must be >= 0");
  require(repeat_window >= 0, "repeat_window must be >= 0");
  require(variation >= 0 && std::isfinite(variation), "variation must be >= 0");
  require(max_time_warp >= 0 && max_time_warp < 1, "max_time_warp must be in [0, 1)");
  require(min_chain_frames >= 1, "min_chain_frames must be >= 1");
  require(std::isfinite(transition_threshold), "transition_threshold must be finite");
  require(transition_threshold_quantile >= 0 && transition_threshold_quantile <= 1,
          "transition_threshold_quantile must be in [0, 1]");
  TransitionSearchParams p;
  p.start_length = transition_start_length;
  p.max_length = transition_max_length;
  p.length_step = transition_length_step;
  p.threshold = 1;  // checked separately above
  p.check();
  beat.check();
}

std::vector<LabelRun> label_runs(const std::vector<int>& labels) {
  std::vector<LabelRun> runs;
  for (std::size_t t = 0; t < labels.size(); ++t) {
    if (runs.empty() || labels[t] != runs.back().label)
      runs.push_back({labels[t], static_cast<int>(t), 1});
    else
      ++runs.back().length;
  }
  return runs;
}

double transition_threshold(const SegmentTable& table, const SynthesisConfig& config) {
  if (config.transition_threshold > 0) return config.transition_threshold;
  const LatentStepStatistics stats = latent_step_statistics(table, config.transition_threshold_quantile);
  if (!(stats.quantile_square_step > 0))
    throw std::invalid_argument(
        "synthesis: cannot derive a transition threshold (training segments have no latent steps); "
        "set transition_threshold");
  return stats.quantile_square_step;
}

namespace {

// Uniform [0, 1) from 53 random bits: the same stream on every platform (std::uniform_real_distribution is not).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

class Synthesizer {
 public:
  Synthesizer(const std::vector<int>& labels, const SegmentTable& table, const LatentPredictor& forward,
              const LatentPredictor& backward, const SynthesisConfig& config, const BeatTarget* beat)
      : labels_(labels), table_(table), forward_(forward), backward_(backward), config_(config),
        frames_(static_cast<int>(labels.size())), rng_(config.seed) {
    if (config.beat_timing) {
      if (!beat) throw std::invalid_argument("synthesize: beat timing needs the speech drive and training wrist speed");
      if (beat->drive.size() != frames_)
        throw std::invalid_argument("synthesize: the speech drive has " + std::to_string(beat->drive.size()) +
                                    " frames for " + std::to_string(frames_) + " labels");
      if (beat->training_speed.size() != table.latent.rows())
        throw std::invalid_argument("synthesize: training wrist speed has " + std::to_string(beat->training_speed.size()) +
                                    " frames for " + std::to_string(table.latent.rows()) + " training frames");
      if (!beat->drive.allFinite() || !beat->training_speed.allFinite())
        throw std::invalid_argument("synthesize: the beat timing curves must be finite");
      // The lag is applied once over the whole track, so a span's first frames see the speech just before it.
      lagged_drive_.resize(frames_);
      for (int t = 0; t < frames_; ++t) lagged_drive_(t) = beat->drive(std::max(t - config.beat.lag_frames, 0));
      beat_config_ = config.beat;
      beat_config_.lag_frames = 0;
      training_speed_ = &beat->training_speed;
    }
    int max_label = -1;
    for (const MotionSegment& s : table.segments) max_label = std::max(max_label, s.label);
    by_label_.resize(static_cast<std::size_t>(max_label + 1));
    for (std::size_t s = 0; s < table.segments.size(); ++s)
      by_label_[static_cast<std::size_t>(table.segments[s].label)].push_back(static_cast<int>(s));
    for (int t = 0; t < frames_; ++t) {
      const int l = labels[static_cast<std::size_t>(t)];
      if (l < 0 || l >= static_cast<int>(by_label_.size()) || by_label_[static_cast<std::size_t>(l)].empty())
        throw InputError("labels", "frame " + std::to_string(t) + ": label " + std::to_string(l) +
                                       " has no training segment");
    }
    const LatentStepStatistics stats = latent_step_statistics(table, config.transition_threshold_quantile);
    latent_scale_ = stats.latent_variance > 0 ? stats.latent_variance : 1.0;
    search_.start_length = config.transition_start_length;
    search_.max_length = config.transition_max_length;
    search_.length_step = config.transition_length_step;
    search_.threshold = transition_threshold(table, config);
    result_.transition_threshold = search_.threshold;
    result_.latent = Eigen::MatrixXd::Zero(frames_, table.dimension());
    result_.source = Eigen::VectorXd::Constant(frames_, std::numeric_limits<double>::quiet_NaN());
  }

  SynthesisResult run(const Progress& progress) {
    const std::vector<LabelRun> runs = label_runs(labels_);
    for (std::size_t r = 0; r < runs.size(); ++r) {
      int position = runs[r].start, remaining = runs[r].length;
      while (remaining > 0) {
        const int placed = place_piece(static_cast<int>(r), runs[r].label, position, remaining);
        if (result_.pieces.size() > 1) join_into_last_piece();
        position += placed;
        remaining -= placed;
      }
      progress.update(static_cast<double>(r + 1) / static_cast<double>(runs.size()), "synthesis");
    }
    return std::move(result_);
  }

 private:
  // Chooses a segment for `remaining` frames at `position`, writes its fitted latent path, returns frames used.
  int place_piece(int run, int label, int position, int remaining) {
    int best = -1;
    double best_cost = std::numeric_limits<double>::infinity();
    for (int c : by_label_[static_cast<std::size_t>(label)]) {
      const MotionSegment& seg = table_.segments[static_cast<std::size_t>(c)];
      double cost = config_.length_weight * std::abs(std::log(static_cast<double>(seg.length) / remaining));
      if (position > 0)
        cost += config_.distance_weight *
                (table_.latent.row(seg.start) - result_.latent.row(position - 1)).squaredNorm() / latent_scale_;
      if (std::find(recent_.begin(), recent_.end(), c) != recent_.end()) cost += config_.repeat_penalty;
      cost += config_.variation * uniform01(rng_);  // drawn for every candidate: the stream does not depend on costs
      if (cost < best_cost) {
        best_cost = cost;
        best = c;
      }
    }
    const MotionSegment& seg = table_.segments[static_cast<std::size_t>(best)];
    const double warp = config_.max_time_warp;
    int used = seg.length, out_length = seg.length;
    if (seg.length >= remaining) {
      out_length = remaining;
      if (seg.length > remaining * (1 + warp)) used = remaining;  // trim the tail; else squeeze all of it
    } else if (seg.length >= remaining * (1 - warp) || remaining - seg.length < config_.min_chain_frames) {
      out_length = remaining;  // stretch
    }                          // else: whole segment, chain another for the rest
    result_.latent.middleRows(position, out_length) =
        time_warp_clip(table_.latent.middleRows(seg.start, used), out_length);
    // The training rows the frames play, warped by the same spline: Catmull-Rom reproduces a straight line exactly,
    // so source[t] is the fractional row whose latent point row t holds.
    const Eigen::VectorXd rows = Eigen::VectorXd::LinSpaced(used, seg.start, seg.start + used - 1);
    result_.source.segment(position, out_length) = time_warp_clip(rows, out_length).col(0);

    SynthesisPiece piece;
    if (training_speed_) {
      const Eigen::VectorXd speed = time_warp_clip(training_speed_->segment(seg.start, used), out_length).col(0);
      const BeatWarp w = beat_warp(speed, lagged_drive_.segment(position, out_length), beat_config_);
      const Eigen::MatrixXd fitted = result_.latent.middleRows(position, out_length);
      result_.latent.middleRows(position, out_length) = apply_time_map(fitted, w.source_time);
      const Eigen::MatrixXd fitted_rows = result_.source.segment(position, out_length);
      result_.source.segment(position, out_length) = apply_time_map(fitted_rows, w.source_time).col(0);
      for (int t = 0; t < out_length; ++t)
        piece.beat_offset = std::max(piece.beat_offset, std::abs(w.source_time[static_cast<size_t>(t)] - t));
    }
    piece.run = run;
    piece.label = label;
    piece.output_start = position;
    piece.output_length = out_length;
    piece.segment = best;
    piece.source_start = seg.start;
    piece.source_length = used;
    result_.pieces.push_back(piece);
    result_.chosen_segments.push_back(best);
    recent_.push_back(best);
    while (static_cast<int>(recent_.size()) > config_.repeat_window) recent_.pop_front();
    return out_length;
  }

  // Transition from the output so far into the piece just placed, or the fallback (drop it, run f alone).
  void join_into_last_piece() {
    const int index = static_cast<int>(result_.pieces.size()) - 1;
    SynthesisPiece& piece = result_.pieces.back();
    const int b = piece.output_start, n = piece.output_length;
    Eigen::MatrixXd& x = result_.latent;
    TransitionRecord record;
    record.to_piece = index;
    if (b < 2) {
      // A 1-frame first run: there are no two frames to transition from, and free-running f from one frame would
      // freeze through the whole new piece. Hold the new piece's first frame over that frame instead.
      x.row(0) = x.row(b);
      result_.source(0) = result_.source(b);
      result_.pieces[static_cast<std::size_t>(index - 1)].dropped = true;
      result_.chosen_segments[static_cast<std::size_t>(index - 1)] = -1;
      record.held_start = true;
      result_.transitions.push_back(record);
      return;
    }
    const bool more_follows = b + n < frames_;
    // Frames each side may give up while keeping its two known points (and, for the new piece, leaving room for
    // its own outgoing transition).
    const int avail_left = b - 2 - free_from_;
    const int avail_right = n < 2 ? -1 : (more_follows ? (n - 2) / 2 : n - 2);
    int left = 0, right = 0;  // generated frames taken before / after b, for the length last tried
    auto ends_for_length = [&](int m) -> std::optional<TransitionEnds> {
      if (avail_left < 0 || avail_right < 0) return std::nullopt;
      const int generated = m - 4;
      int take_left = std::min((generated + 1) / 2, avail_left);
      int take_right = generated - take_left;
      if (take_right > avail_right) {
        take_right = avail_right;
        take_left = generated - take_right;
      }
      if (take_left > avail_left) return std::nullopt;
      left = take_left;  // only for lengths that fit, so they describe the last path tried
      right = take_right;
      TransitionEnds e;
      e.first = x.row(b - left - 2).transpose();
      e.second = x.row(b - left - 1).transpose();
      e.second_last = x.row(b + right).transpose();
      e.last = x.row(b + right + 1).transpose();
      return e;
    };
    const TransitionSearchResult found = search_transition(ends_for_length, forward_, backward_, search_);

    record.length = found.length;
    record.tries = found.tries;
    record.accepted = found.accepted;
    record.mean_square_step = found.tries > 0 ? found.path.mean_square_step : 0;
    record.mean_square_disagreement = found.tries > 0 ? found.path.mean_square_disagreement : 0;
    if (found.tries > 0) record.output_start = b - left - 2;
    if (found.accepted) {
      const int first = b - left - 2;
      for (int k = 2; k <= found.length - 3; ++k) {
        x.row(first + k) = found.path.path.row(k);
        result_.source(first + k) = std::numeric_limits<double>::quiet_NaN();
      }
      free_from_ = b + right;
    } else {
      // Fallback: drop the piece and continue from the previous one with f alone over its frames.
      piece.dropped = true;
      result_.chosen_segments.back() = -1;
      x.middleRows(b, n) = roll_forward(x.row(b - 2).transpose(), x.row(b - 1).transpose(), n, forward_);
      result_.source.segment(b, n).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    result_.transitions.push_back(record);
  }

  const std::vector<int>& labels_;
  const SegmentTable& table_;
  const LatentPredictor& forward_;
  const LatentPredictor& backward_;
  const SynthesisConfig& config_;
  const int frames_;
  std::mt19937_64 rng_;
  std::vector<std::vector<int>> by_label_;  // label -> segment indices, in table order
  double latent_scale_ = 1;
  TransitionSearchParams search_;
  std::deque<int> recent_;                  // last repeat_window chosen segments
  int free_from_ = 0;                       // earliest output frame a transition may overwrite or take as a known point
  const Eigen::VectorXd* training_speed_ = nullptr;  // beat timing on: [N]
  Eigen::VectorXd lagged_drive_;            // [T] drive(t - lag)
  BeatWarpConfig beat_config_;
  SynthesisResult result_;
};

}  // namespace

SynthesisResult synthesize(const std::vector<int>& labels, const SegmentTable& table, const LatentPredictor& forward,
                           const LatentPredictor& backward, const SynthesisConfig& config, const Progress& progress,
                           const BeatTarget* beat) {
  config.check();
  table.check();
  if (table.segments.empty()) throw std::invalid_argument("synthesize: the segment table is empty");
  Synthesizer synthesizer(labels, table, forward, backward, config, beat);
  return synthesizer.run(progress);
}

Eigen::MatrixXd decode_resampled(const PoseDecoder& decoder, const Eigen::MatrixXd& latent, double fps_in,
                                 double fps_out, long frame_count_out) {
  const Eigen::MatrixXd resampled = resample_latent(latent, fps_in, fps_out, frame_count_out);
  Eigen::MatrixXd poses = decoder.decode(resampled);
  if (poses.rows() != resampled.rows())
    throw std::invalid_argument("decode_resampled: decoder returned " + std::to_string(poses.rows()) + " rows for " +
                                std::to_string(resampled.rows()) + " latent frames");
  return poses;
}

}  // namespace coverbal::synth
