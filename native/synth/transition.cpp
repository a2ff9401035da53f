// SPDX-License-Identifier: GPL-3.0-or-later
#include "synth/transition.h"

#include <stdexcept>
#include <string>

namespace coverbal::synth {

namespace {

Eigen::VectorXd checked_predict(const LatentPredictor& predictor, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                const char* which) {
  Eigen::VectorXd x = predictor.predict(a, b);
  if (x.size() != a.size())
    throw std::invalid_argument(std::string("transition: ") + which + " predictor returned dimension " +
                                std::to_string(x.size()) + ", expected " + std::to_string(a.size()));
  return x;
}

void check_ends(const TransitionEnds& ends, int length) {
  if (length < 4) throw std::invalid_argument("interpolate_transition: length must be >= 4, got " + std::to_string(length));
  const Eigen::Index q = ends.first.size();
  if (ends.second.size() != q || ends.second_last.size() != q || ends.last.size() != q)
    throw std::invalid_argument("interpolate_transition: the four known points differ in dimension");
}

// The path of length m whose forward rows 2 .. m-3 are forward_rows' rows 0 .. m-5.
TransitionPath blend_transition(const TransitionEnds& ends, int m, const Eigen::Ref<const Eigen::MatrixXd>& forward_rows,
                                const LatentPredictor& backward) {
  const Eigen::Index q = ends.first.size();
  TransitionPath out;
  out.forward.resize(m, q);
  out.backward.resize(m, q);
  out.path.resize(m, q);
  for (Eigen::MatrixXd* p : {&out.forward, &out.backward, &out.path}) {
    p->row(0) = ends.first.transpose();
    p->row(1) = ends.second.transpose();
    p->row(m - 2) = ends.second_last.transpose();
    p->row(m - 1) = ends.last.transpose();
  }
  if (m > 4) out.forward.middleRows(2, m - 4) = forward_rows.topRows(m - 4);
  // backward[k] = g(backward[k+2], backward[k+1]),  k = M-3 .. 2
  Eigen::VectorXd a = ends.last, b = ends.second_last;
  for (int k = m - 3; k >= 2; --k) {
    Eigen::VectorXd x = checked_predict(backward, a, b, "backward");
    out.backward.row(k) = x.transpose();
    a = std::move(b);
    b = std::move(x);
  }
  // path[k] = (forward[k] (M-2-k) + backward[k] (k-1)) / (M-3)
  for (int k = 2; k <= m - 3; ++k) {
    const double wf = static_cast<double>(m - 2 - k), wb = static_cast<double>(k - 1);
    out.path.row(k) = (wf * out.forward.row(k) + wb * out.backward.row(k)) / static_cast<double>(m - 3);
  }
  out.mean_square_step = mean_square_step(out.path);
  if (m > 4) {
    out.mean_square_disagreement =
        (out.forward.middleRows(2, m - 4) - out.backward.middleRows(2, m - 4)).rowwise().squaredNorm().mean();
  }
  return out;
}

}  // namespace

void ForwardRun::start(const Eigen::VectorXd& first, const Eigen::VectorXd& second) {
  if (first.size() != second.size()) throw std::invalid_argument("forward run: points differ in dimension");
  if (started_ && first.size() == first_.size() && first == first_ && second == second_) return;
  first_ = first;
  second_ = second;
  computed_ = 0;
  started_ = true;
  if (rows_.cols() != first.size()) rows_.resize(0, first.size());
}

Eigen::Ref<const Eigen::MatrixXd> ForwardRun::rows(Eigen::Index count) {
  if (!started_) throw std::logic_error("forward run: rows() before start()");
  if (count < 0) throw std::invalid_argument("forward run: negative count");
  if (count <= computed_) return rows_.topRows(count);
  if (rows_.rows() < count) {
    Eigen::MatrixXd grown(std::max<Eigen::Index>(count, 2 * rows_.rows()), first_.size());
    if (computed_ > 0) grown.topRows(computed_) = rows_.topRows(computed_);
    rows_ = std::move(grown);
  }
  for (Eigen::Index r = computed_; r < count; ++r) {
    const Eigen::VectorXd a = r >= 2 ? Eigen::VectorXd(rows_.row(r - 2).transpose()) : r == 1 ? second_ : first_;
    const Eigen::VectorXd b = r >= 1 ? Eigen::VectorXd(rows_.row(r - 1).transpose()) : second_;
    rows_.row(r) = checked_predict(forward_, a, b, "forward").transpose();
    ++predictions_;
  }
  computed_ = count;
  return rows_.topRows(count);
}

TransitionPath interpolate_transition(const TransitionEnds& ends, int length, const LatentPredictor& forward,
                                      const LatentPredictor& backward) {
  check_ends(ends, length);
  ForwardRun run(forward);
  run.start(ends.first, ends.second);
  return blend_transition(ends, length, run.rows(length - 4), backward);
}

double mean_square_step(const Eigen::MatrixXd& path) {
  if (path.rows() < 2) throw std::invalid_argument("mean_square_step: need at least 2 frames");
  double sum = 0;
  for (Eigen::Index k = 0; k + 1 < path.rows(); ++k) sum += (path.row(k + 1) - path.row(k)).squaredNorm();
  return sum / static_cast<double>(path.rows() - 1);
}

void TransitionSearchParams::check() const {
  if (start_length < 5) throw std::invalid_argument("transition: start_length must be >= 5 (M = 5 is the smallest)");
  if (max_length < start_length) throw std::invalid_argument("transition: max_length must be >= start_length");
  if (length_step < 1) throw std::invalid_argument("transition: length_step must be >= 1");
  if (!(threshold > 0)) throw std::invalid_argument("transition: threshold must be > 0");
}

TransitionSearchResult search_transition(const EndsForLength& ends_for_length, const LatentPredictor& forward,
                                         const LatentPredictor& backward, const TransitionSearchParams& params) {
  ForwardRun run(forward);
  return search_transition(ends_for_length, run, backward, params);
}

TransitionSearchResult search_transition(const EndsForLength& ends_for_length, ForwardRun& run,
                                         const LatentPredictor& backward, const TransitionSearchParams& params) {
  params.check();
  TransitionSearchResult result;
  for (int m = params.start_length; m <= params.max_length; m += params.length_step) {
    std::optional<TransitionEnds> ends = ends_for_length(m);
    if (!ends) break;  // this and every longer length do not fit
    check_ends(*ends, m);
    run.start(ends->first, ends->second);  // keeps the rows already made when the left ends did not move
    result.path = blend_transition(*ends, m, run.rows(m - 4), backward);
    result.length = m;
    ++result.tries;
    if (result.path.mean_square_step <= params.threshold) {
      result.accepted = true;
      break;
    }
  }
  return result;
}

TransitionSearchResult search_transition(const TransitionEnds& ends, const LatentPredictor& forward,
                                         const LatentPredictor& backward, const TransitionSearchParams& params) {
  return search_transition([&ends](int) { return std::optional<TransitionEnds>(ends); }, forward, backward, params);
}

Eigen::MatrixXd roll_forward(const Eigen::VectorXd& before_last, const Eigen::VectorXd& last, long count,
                             const LatentPredictor& forward) {
  if (count < 0) throw std::invalid_argument("roll_forward: negative count");
  if (before_last.size() != last.size()) throw std::invalid_argument("roll_forward: points differ in dimension");
  ForwardRun run(forward);
  run.start(before_last, last);
  return run.rows(count);
}

}  // namespace coverbal::synth
