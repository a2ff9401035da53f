// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/synthesis_stream.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

#include "common/error.h"
#include "synth/resample.h"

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
    : table_(table), backward_(backward), decoder_(decoder), capture_(capture), run_(forward),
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
  std::size_t most = 0;
  for (const auto& c : by_label_) most = std::max(most, c.size());
  ranked_.reserve(most);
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
  // A plan holds one piece's frames: a segment stretched by at most 1 / (1 - max_time_warp) (a transition takes the
  // place of its first rows; the fallback runs as long).
  max_stretch_ = 1.0 / (1.0 - config.max_time_warp);
  const auto capacity = static_cast<Eigen::Index>(std::ceil(longest * max_stretch_)) + 1;
  plan_x_.resize(capacity, Q_);
  plan_y_.resize(capacity, D_);
  plan_source_.resize(capacity);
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
  ranked_.clear();
  const double typical = expected_remaining(label, label == label_ ? run_elapsed_ : 0);
  typical_ = typical;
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
    const double log_ratio = std::log(static_cast<double>(seg.length) / typical);
    double cost = config_.length_weight * (log_ratio < 0 ? -log_ratio : kLongerSegmentWeight * log_ratio);
    if (!first) cost += config_.distance_weight * (table_.latent.row(seg.start).transpose() - x_[1]).squaredNorm() / latent_scale_;
    if (std::find(recent_.begin(), recent_.end(), c) != recent_.end()) cost += config_.repeat_penalty;
    cost += config_.variation * uniform01(rng_);  // drawn for every candidate, skipped or not
    if (!skip) ranked_.emplace_back(cost, c);
  }
  // The cheapest few in order (ties: the earlier segment, as a strict minimum over the table's order would pick).
  const auto tries = std::min<std::ptrdiff_t>(kTransitionCandidates, static_cast<std::ptrdiff_t>(ranked_.size()));
  std::partial_sort(ranked_.begin(), ranked_.begin() + tries, ranked_.end());
  ranked_.resize(static_cast<std::size_t>(tries));
  return ranked_.front().second;
}

long SynthesisStream::piece_length(const MotionSegment& seg) const {
  if (typical_ <= seg.length) return seg.length;
  // At most max_stretch_ times slower: (length - 1) / (seg.length - 1) rows' worth of frames per row.
  const auto longest = static_cast<long>(std::floor(1 + (seg.length - 1) * max_stretch_ + 1e-9));
  return std::max<long>(seg.length, std::min(static_cast<long>(std::lround(typical_)), longest));
}

void SynthesisStream::stretch_piece(const MotionSegment& seg, long length) {
  piece_source_.resize(length);
  if (length == seg.length) {
    piece_x_ = table_.latent.middleRows(seg.start, seg.length);
    for (long k = 0; k < length; ++k) piece_source_(k) = static_cast<double>(seg.start + k);
    return;
  }
  piece_x_ = time_warp_clip(table_.latent.middleRows(seg.start, seg.length), length);
  const double scale = static_cast<double>(seg.length - 1) / static_cast<double>(length - 1);
  for (long k = 0; k < length; ++k) piece_source_(k) = static_cast<double>(seg.start) + static_cast<double>(k) * scale;
  piece_source_(length - 1) = static_cast<double>(seg.start + seg.length - 1);
}

void SynthesisStream::plan_start(int segment) {
  const MotionSegment& seg = table_.segments[static_cast<std::size_t>(segment)];
  plan_kind_ = PlanKind::kStart;
  stretch_piece(seg, piece_length(seg));
  plan_size_ = piece_x_.rows();
  plan_x_.topRows(plan_size_) = piece_x_;
  plan_source_.head(plan_size_) = piece_source_;
  finish_plan(0, segment, false);
}

void SynthesisStream::plan_into() {
  for (const auto& candidate : ranked_)
    if (plan_transition(candidate.second)) return;
  // The fallback over the frames the cheapest segment's piece would have played.
  const MotionSegment& seg = table_.segments[static_cast<std::size_t>(ranked_.front().second)];
  const long L = piece_length(seg);
  run_.start(x_[0], x_[1]);  // the candidates' forward trajectory, as far as they ran it
  plan_x_.topRows(L) = run_.rows(L);
  plan_source_.head(L).setConstant(kGenerated);
  plan_size_ = L;
  plan_kind_ = PlanKind::kFallback;
  finish_plan(L, -1, true);
}

bool SynthesisStream::plan_transition(int segment) {
  const MotionSegment& seg = table_.segments[static_cast<std::size_t>(segment)];
  stretch_piece(seg, piece_length(seg));
  const long L = piece_x_.rows();
  auto ends_for_length = [&](int m) -> std::optional<TransitionEnds> {
    if (m - 2 > L) return std::nullopt;  // both right known points inside the piece
    TransitionEnds e;
    e.first = x_[0];
    e.second = x_[1];
    e.second_last = piece_x_.row(m - 4).transpose();
    e.last = piece_x_.row(m - 3).transpose();
    return e;
  };
  // Every candidate's every length runs f from the emitted frames: run_ makes each of those predictions once.
  const TransitionSearchResult found = search_transition(ends_for_length, run_, backward_, search_);
  if (found.accepted) {
    const long generated = found.length - 4;
    plan_x_.topRows(generated) = found.path.path.middleRows(2, generated);
    plan_source_.head(generated).setConstant(kGenerated);
    const long played = L - generated;
    plan_x_.middleRows(generated, played) = piece_x_.middleRows(generated, played);
    plan_source_.segment(generated, played) = piece_source_.segment(generated, played);
    plan_size_ = L;
    plan_kind_ = PlanKind::kTransition;
    finish_plan(generated, segment, false);
    return true;
  }
  return false;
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
  for (Eigen::Index k = generated; k < plan_size_; ++k) {
    const double src = plan_source_(k);
    const auto row = static_cast<Eigen::Index>(std::floor(src));
    if (src == static_cast<double>(row)) {
      plan_y_.row(k) = Y.row(row);  // a captured frame as it is
    } else {  // a stretched piece: the Catmull-Rom of its segment's captured poses (as offline's time warp)
      const MotionSegment& seg = table_.segments[static_cast<std::size_t>(segment)];
      plan_y_.row(k) = catmull_rom_at(Y.middleRows(seg.start, seg.length), src - seg.start).transpose();
    }
  }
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
  plan_y_.topRows(generated) = join_generated_runs(mean, known_poses, known, capture_->fps).middleRows(2, generated);
}

const Eigen::VectorXd& SynthesisStream::push(int label) {
  check_label(label);
  if (counts_.frames == 0) {
    plan_start(choose(label, true));
  } else if (label != label_) {
    if (!plan_started_) ++counts_.discarded;
    choose(label, false);
    plan_into();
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
  if (plan_pos_ == plan_size_) {
    choose(label_, false);
    plan_into();
  }
  next_ = plan_y_.row(plan_pos_).transpose();
  return pose_;
}

}  // namespace coverbal::synth
