// SPDX-License-Identifier: GPL-3.0-or-later
#include "crf/train.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "crf/objective.h"

namespace coverbal::crf {

void TrainConfig::check() const {
  observation.check();
  lbfgs.check();
  if (!(l2 >= 0) || !std::isfinite(l2)) throw std::invalid_argument("crf train: l2 must be finite and >= 0");
  if (!(holdout_fraction >= 0 && holdout_fraction < 1))
    throw std::invalid_argument("crf train: holdout_fraction must be in [0, 1)");
  stopping.check();
}

TrainResult train_crf(const std::vector<Eigen::MatrixXd>& features, const std::vector<std::vector<int>>& labels,
                      const std::vector<std::string>& label_names, const TrainConfig& config,
                      const std::function<void(const TrainingLogEntry&)>& on_log, const Progress& progress) {
  using Clock = std::chrono::steady_clock;
  const auto started = Clock::now();
  config.check();
  const int K = static_cast<int>(label_names.size());
  if (K < 1) throw std::invalid_argument("crf train: need at least one label name");
  if (features.empty()) throw std::invalid_argument("crf train: no training sequences");
  if (features.size() != labels.size())
    throw std::invalid_argument("crf train: " + std::to_string(features.size()) + " feature sequences but " +
                                std::to_string(labels.size()) + " label sequences");

  // Split each sequence into a training head and a held-out tail (blocked, so no frame is near its copy).
  std::vector<Eigen::MatrixXd> train_raw, heldout_raw;
  std::vector<std::vector<int>> train_labels, heldout_labels;
  for (size_t n = 0; n < features.size(); ++n) {
    const Eigen::Index T = features[n].rows();
    if (static_cast<Eigen::Index>(labels[n].size()) != T)
      throw std::invalid_argument("crf train: sequence " + std::to_string(n) + " has " +
                                  std::to_string(labels[n].size()) + " labels for " + std::to_string(T) + " frames");
    if (T < 1) throw std::invalid_argument("crf train: sequence " + std::to_string(n) + " is empty");
    const auto tail = static_cast<Eigen::Index>(std::floor(config.holdout_fraction * static_cast<double>(T)));
    const Eigen::Index head = T - tail;
    if (tail >= 1 && head >= 1) {
      train_raw.push_back(features[n].topRows(head));
      train_labels.emplace_back(labels[n].begin(), labels[n].begin() + head);
      heldout_raw.push_back(features[n].bottomRows(tail));
      heldout_labels.emplace_back(labels[n].begin() + head, labels[n].end());
    } else {
      train_raw.push_back(features[n]);
      train_labels.push_back(labels[n]);
    }
  }
  if (config.holdout_fraction > 0 && heldout_raw.empty())
    throw std::invalid_argument("crf train: sequences too short for the requested held-out fraction");

  TrainResult result;
  result.model.label_names = label_names;
  result.model.observations = ObservationMap::fit(config.observation, train_raw);
  const ObservationMap& map = result.model.observations;
  auto expand_all = [&](const std::vector<Eigen::MatrixXd>& raw, std::vector<std::vector<int>>& y) {
    std::vector<CrfSequence> out(raw.size());
    for (size_t n = 0; n < raw.size(); ++n) {
      out[n].base = map.expand(raw[n]);
      out[n].labels = std::move(y[n]);
    }
    return out;
  };
  const std::vector<CrfSequence> train_set = expand_all(train_raw, train_labels);
  const std::vector<CrfSequence> heldout_set = expand_all(heldout_raw, heldout_labels);
  progress.update(0.02, "expanding features");

  CrfObjective objective(map, K, train_set, config.l2, config.transitions);
  result.training_frames = objective.frame_count();
  std::unique_ptr<CrfObjective> heldout;
  if (!heldout_set.empty()) {
    heldout = std::make_unique<CrfObjective>(map, K, heldout_set, 0.0, config.transitions);
    result.heldout_frames = heldout->frame_count();
  }

  const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(objective.dimension());
  optim::EarlyStopping stopping(config.stopping);
  if (heldout) stopping.record(0, heldout->mean_negative_log_likelihood(x0), x0);

  auto on_iteration = [&](const optim::IterationLog& it) {
    TrainingLogEntry e;
    e.iteration = it.iteration;
    e.loss = it.value;
    e.gradient_norm = it.gradient_norm;
    e.evaluations = it.evaluations;
    e.seconds = it.seconds;
    e.heldout_loss = std::numeric_limits<double>::quiet_NaN();
    bool keep_going = true;
    if (heldout && it.point) {
      e.heldout_loss = heldout->mean_negative_log_likelihood(*it.point);
      keep_going = stopping.record(it.iteration, e.heldout_loss, *it.point);
    }
    result.log.push_back(e);
    if (on_log) on_log(e);
    return keep_going;
  };

  const optim::LbfgsResult opt =
      optim::minimize_lbfgs(objective, x0, config.lbfgs, on_iteration, progress.sub(0.02, 1.0));
  result.cancelled = opt.cancelled;
  result.converged = opt.converged;
  result.stop_reason = stopping.stopped() ? "early stopping: held-out loss did not improve for " +
                                                std::to_string(config.stopping.patience) + " iterations"
                                          : opt.stop_reason;
  Eigen::VectorXd best_x = opt.x;
  result.best_iteration = opt.iterations;
  if (heldout && stopping.has_best()) {
    best_x = stopping.best_point();
    result.best_iteration = stopping.best_iteration();
  }
  objective.unpack(best_x, result.model);
  result.model.check();
  result.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  return result;
}

}  // namespace coverbal::crf
