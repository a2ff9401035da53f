// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/synthesis_stream.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "common/error.h"

namespace coverbal::synth {
namespace {

constexpr double kGenerated = std::numeric_limits<double>::quiet_NaN();

// The same [0, 1) stream as synthesize()'s (53 random bits).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

const SynthesisConfig& checked(const SynthesisConfig& config, const SegmentTable& table) {
  config.check();
  if (config.beat_timing) throw std::invalid_argument("synthesis stream: beat timing is not streamed");
  table.check();
  if (table.segments.empty()) throw std::invalid_argument("synthesis stream: the segment table is empty");
  return config;
}

}  // namespace

SynthesisStream::SynthesisStream(const SegmentTable& table, const LatentPredictor& forward,
                                 const LatentPredictor& backward, const PoseDecoder& decoder,
                                 const CaptureData* capture, const SynthesisConfig& config)
    : table_(table), forward_(forward), backward_(backward), decoder_(decoder), capture_(capture),
      config_(checked(config, table)), rng_(config.seed) {
  Q_ = table.dimension();
  if (capture_) {
    capture_->check();
    if (capture_->poses->rows() != table.latent.rows())
      throw std::invalid_argument("synthesis stream: " + std::to_string(capture_->poses->rows()) +
                                  " training poses for " + std::to_string(table.latent.rows()) + " latent rows");
    D_ = capture_->poses->cols();
  } else {
    D_ = decoder_.decode(table.latent.topRows(1)).cols();
  }
  int max_label = -1, longest = 1;
  for (const MotionSegment& s : table.segments) {
    max_label = std::max(max_label, s.label);
    longest = std::max(longest, s.length);
  }
  by_label_.resize(static_cast<std::size_t>(max_label + 1));
  for (std::size_t s = 0; s < table.segments.size(); ++s)
    by_label_[static_cast<std::size_t>(table.segments[s].label)].push_back(static_cast<int>(s));
  run_lengths_.resize(by_label_.size());
  for (std::size_t l = 0; l < by_label_.size(); ++l) {
    for (int seg : by_label_[l]) run_lengths_[l].push_back(table.segments[static_cast<std::size_t>(seg)].length);
    std::sort(run_lengths_[l].begin(), run_lengths_[l].end());
  }
  const LatentStepStatistics stats = latent_step_statistics(table, config.transition_threshold_quantile);
  latent_scale_ = stats.latent_variance > 0 ? stats.latent_variance : 1.0;
  search_.start_length = config.transition_start_length;
  search_.max_length = config.transition_max_length;
  search_.length_step = config.transition_length_step;
  search_.threshold = synth::transition_threshold(table, config);
  // A plan holds one segment's frames (a transition takes the place of its first rows; the fallback runs as long).
  plan_x_.resize(longest, Q_);
  plan_y_.resize(longest, D_);
  plan_source_.resize(longest);
  for (auto& v : x_) v = Eigen::VectorXd::Zero(Q_);
  for (auto& v : y_) v = Eigen::VectorXd::Zero(D_);
  pose_ = Eigen::VectorXd::Zero(D_);
  next_ = Eigen::VectorXd::Zero(D_);
}

void SynthesisStream::check_label(int label) const {
  if (label < 0 || label >= static_cast<int>(by_label_.size()) || by_label_[static_cast<std::size_t>(label)].empty())
    throw InputError("labels", "frame " + std::to_string(counts_.frames) + ": label " + std::to_string(label) +
                                   " has no training segment");
}

double SynthesisStream::expected_remaining(int label, long elapsed) const {
  const std::vector<int>& lengths = run_lengths_[static_cast<std::size_t>(label)];
  const auto first = std::upper_bound(lengths.begin(), lengths.end(), elapsed);
  if (first == lengths.end()) return std::max(1.0, static_cast<double>(lengths.back()) / 2);
  double sum = 0;
  for (auto it = first; it != lengths.end(); ++it) sum += static_cast<double>(*it - elapsed);
  return sum / static_cast<double>(lengths.end() - first);
}

int SynthesisStream::choose(int label, bool first) {
  int best = -1;
  double best_cost = std::numeric_limits<double>::infinity();
  const double typical = expected_remaining(label, label == label_ ? run_elapsed_ : 0);
  const std::vector<int>& candidates = by_label_[static_cast<std::size_t>(label)];
  // A transition needs the segment to hold its two right known points past its generated frames: a shorter one
  // could only ever be the fallback. Such segments are left out while a longer one of the label exists.
  const int shortest = search_.start_length - 2;
  const bool any_long = std::any_of(candidates.begin(), candidates.end(), [&](int c) {
    return table_.segments[static_cast<std::size_t>(c)].length >= shortest;
  });
  for (int c : candidates) {
    const MotionSegment& seg = table_.segments[static_cast<std::size_t>(c)];
    const bool skip = !first && any_long && seg.length < shortest;
    double cost = config_.length_weight * std::abs(std::log(static_cast<double>(seg.length) / typical));
    if (!first) cost += config_.distance_weight * (table_.latent.row(seg.start).transpose() - x_[1]).squaredNorm() / latent_scale_;
    if (std::find(recent_.begin(), recent_.end(), c) != recent_.end()) cost += config_.repeat_penalty;
    cost += config_.variation * uniform01(rng_);  // drawn for every candidate, skipped or not
    if (!skip && cost < best_cost) {
      best_cost = cost;
      best = c;
    }
  }
  return best;
}

void SynthesisStream::plan_start(int segment) {
  const MotionSegment& seg = table_.segments[static_cast<std::size_t>(segment)];
  plan_kind_ = PlanKind::kStart;
  plan_x_.topRows(seg.length) = table_.latent.middleRows(seg.start, seg.length);
  for (int k = 0; k < seg.length; ++k) plan_source_(k) = seg.start + k;
  plan_size_ = seg.length;
  finish_plan(0, segment, false);
}

void SynthesisStream::plan_into(int segment) {
  const MotionSegment& seg = table_.segments[static_cast<std::size_t>(segment)];
  const int L = seg.length;
  auto ends_for_length = [&](int m) -> std::optional<TransitionEnds> {
    if (m - 2 > L) return std::nullopt;  // both right known points inside the segment
    TransitionEnds e;
    e.first = x_[0];
    e.second = x_[1];
    e.second_last = table_.latent.row(seg.start + m - 4).transpose();
    e.last = table_.latent.row(seg.start + m - 3).transpose();
    return e;
  };
  const TransitionSearchResult found = search_transition(ends_for_length, forward_, backward_, search_);
  if (found.accepted) {
    const long generated = found.length - 4;
    plan_x_.topRows(generated) = found.path.path.middleRows(2, generated);
    plan_source_.head(generated).setConstant(kGenerated);
    const long played = L - generated;
    plan_x_.middleRows(generated, played) = table_.latent.middleRows(seg.start + generated, played);
    for (long k = generated; k < L; ++k) plan_source_(k) = static_cast<double>(seg.start + k);
    plan_size_ = L;
    plan_kind_ = PlanKind::kTransition;
    finish_plan(generated, segment, false);
    return;
  }
  plan_x_.topRows(L) = roll_forward(x_[0], x_[1], L, forward_);
  plan_source_.head(L).setConstant(kGenerated);
  plan_size_ = L;
  plan_kind_ = PlanKind::kFallback;
  finish_plan(L, -1, true);
}

// Poses of the plan: the captured rows, and the generated first `generated` rows joined to the emitted frames (and
// to the two captured rows after them unless the piece was dropped); or the GP mean throughout.
void SynthesisStream::finish_plan(long generated, int segment, bool dropped) {
  plan_pos_ = 0;
  plan_segment_ = segment;
  plan_started_ = false;
  if (!capture_) {
    const Eigen::MatrixXd mean = decoder_.decode(plan_x_.topRows(plan_size_));
    if (mean.rows() != plan_size_ || mean.cols() != D_)
      throw std::invalid_argument("synthesis stream: the decoder returned " + std::to_string(mean.rows()) + "x" +
                                  std::to_string(mean.cols()) + " poses for " + std::to_string(plan_size_) + "x" +
                                  std::to_string(D_));
    plan_y_.topRows(plan_size_) = mean;
    return;
  }
  const Eigen::MatrixXd& Y = *capture_->poses;
  for (Eigen::Index k = generated; k < plan_size_; ++k)
    plan_y_.row(k) = Y.row(static_cast<Eigen::Index>(plan_source_(k)));
  if (generated == 0) return;
  // Window: the two emitted frames, the generated rows, and the two captured rows after them (when there are).
  const Eigen::Index right = dropped ? 0 : 2, W = 2 + generated + right;
  Eigen::MatrixXd window(W, Q_), known_poses = Eigen::MatrixXd::Zero(W, D_);
  std::vector<bool> known(static_cast<std::size_t>(W), false);
  window.row(0) = x_[0].transpose();
  window.row(1) = x_[1].transpose();
  window.middleRows(2, generated + right) = plan_x_.topRows(generated + right);
  known_poses.row(0) = y_[0].transpose();
  known_poses.row(1) = y_[1].transpose();
  known[0] = known[1] = true;
  for (Eigen::Index k = 0; k < right; ++k) {
    known_poses.row(2 + generated + k) = plan_y_.row(generated + k);
    known[static_cast<std::size_t>(2 + generated + k)] = true;
  }
  const Eigen::MatrixXd mean = decoder_.decode(window);
  if (mean.rows() != W || mean.cols() != D_)
    throw std::invalid_argument("synthesis stream: the decoder returned " + std::to_string(mean.rows()) + "x" +
                                std::to_string(mean.cols()) + " poses for " + std::to_string(W) + "x" +
                                std::to_string(D_));
  plan_y_.topRows(generated) = join_generated_runs(mean, known_poses, known).middleRows(2, generated);
}

const Eigen::VectorXd& SynthesisStream::push(int label) {
  check_label(label);
  if (counts_.frames == 0) {
    plan_start(choose(label, true));
  } else if (label != label_) {
    if (!plan_started_) ++counts_.discarded;
    plan_into(choose(label, false));
  }
  // Emit the plan's next frame.
  if (!plan_started_) {  // a plan is counted once it plays (a chain a label change replaced never did)
    plan_started_ = true;
    ++counts_.pieces;
    if (plan_kind_ == PlanKind::kTransition) ++counts_.transitions;
    if (plan_kind_ == PlanKind::kFallback) ++counts_.fallbacks;
    if (plan_segment_ >= 0) {
      recent_.push_back(plan_segment_);
      while (static_cast<int>(recent_.size()) > config_.repeat_window) recent_.pop_front();
    }
  }
  const Eigen::Index k = plan_pos_++;
  x_[1].swap(x_[0]);  // the frame before becomes x_{t-2} (the first frame counts twice: below)
  y_[1].swap(y_[0]);
  x_[1] = plan_x_.row(k).transpose();
  y_[1] = plan_y_.row(k).transpose();
  if (counts_.frames == 0) {
    x_[0] = x_[1];
    y_[0] = y_[1];
  }
  last_source_ = plan_source_(k);
  pose_ = y_[1];
  run_elapsed_ = label == label_ ? run_elapsed_ + 1 : 1;
  label_ = label;
  ++counts_.frames;
  // The piece ran out: plan the next one of the same label now, so that the next frame is always planned.
  if (plan_pos_ == plan_size_) plan_into(choose(label_, false));
  next_ = plan_y_.row(plan_pos_).transpose();
  return pose_;
}

}  // namespace coverbal::synth
