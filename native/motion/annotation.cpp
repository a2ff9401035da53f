// SPDX-License-Identifier: GPL-3.0-or-later
#include "motion/annotation.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/error.h"

namespace coverbal::motion {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool contains(const std::string& s, const char* part) { return s.find(part) != std::string::npos; }

// Splits a name into alphanumeric tokens, also at lower->upper case changes ("LeftHand" -> left, hand).
std::vector<std::string> tokens(const std::string& name) {
  std::vector<std::string> out;
  std::string cur;
  for (size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      if (!cur.empty()) out.push_back(lower(cur));
      cur.clear();
      continue;
    }
    if (!cur.empty() && std::isupper(c) && std::islower(static_cast<unsigned char>(cur.back()))) {
      out.push_back(lower(cur));
      cur.clear();
    }
    cur += static_cast<char>(c);
  }
  if (!cur.empty()) out.push_back(lower(cur));
  return out;
}

int side_of(const std::string& name) {  // +1 left, -1 right, 0 unknown
  for (const auto& t : tokens(name)) {
    if (t == "left" || t == "l" || t == "lft") return 1;
    if (t == "right" || t == "r" || t == "rt" || t == "rgt") return -1;
  }
  const std::string n = lower(name);
  if (contains(n, "left")) return 1;
  if (contains(n, "right")) return -1;
  return 0;
}

int depth_of(const Skeleton& sk, int j) {
  int d = 0;
  while (sk.joints[static_cast<size_t>(j)].parent >= 0) {
    j = sk.joints[static_cast<size_t>(j)].parent;
    ++d;
  }
  return d;
}

}  // namespace

const std::vector<AnnotationSchemeInfo>& annotation_schemes() {
  static const std::vector<AnnotationSchemeInfo> all = {
      {AnnotationScheme::kWristHeight, "wrist-height", "Gesture / Rest",
       "The paper's labels: gesture while a wrist is raised above the threshold, else non-gesture"},
      {AnnotationScheme::kActivity, "activity", "Activity Levels",
       "Rest / low / high activity by wrist speed (one strip per level in the sequencer)"},
  };
  return all;
}

const char* annotation_scheme_name(AnnotationScheme scheme) {
  for (const auto& s : annotation_schemes())
    if (s.scheme == scheme) return s.name;
  return "?";
}

std::string annotation_scheme_names(const char* separator) {
  std::string out;
  for (const auto& s : annotation_schemes()) out += (out.empty() ? "" : separator) + std::string(s.name);
  return out;
}

AnnotationScheme parse_annotation_scheme(const std::string& name) {
  for (const auto& s : annotation_schemes())
    if (name == s.name) return s.scheme;
  throw std::invalid_argument("unknown annotation scheme '" + name + "' (" + annotation_scheme_names() + ")");
}

void AnnotationConfig::check() const {
  auto require = [](bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument("annotation config: " + what);
  };
  require(std::isfinite(threshold), "threshold must be finite");
  require(up_axis >= 0 && up_axis <= 2, "up_axis must be 0, 1 or 2");
  if (scheme != AnnotationScheme::kActivity) return;
  const ActivityConfig& a = activity;
  require(!a.speed_thresholds.empty(), "the activity scheme needs at least one speed threshold");
  for (size_t k = 0; k < a.speed_thresholds.size(); ++k) {
    require(std::isfinite(a.speed_thresholds[k]) && a.speed_thresholds[k] > 0, "speed thresholds must be > 0");
    require(k == 0 || a.speed_thresholds[k] > a.speed_thresholds[k - 1], "speed thresholds must be ascending");
  }
  require(std::isfinite(a.smoothing_s) && a.smoothing_s >= 0, "smoothing_s must be >= 0");
  require(std::isfinite(a.hysteresis) && a.hysteresis >= 0 && a.hysteresis < 1, "hysteresis must be in [0, 1)");
  require(std::isfinite(a.min_run_s) && a.min_run_s >= 0, "min_run_s must be >= 0");
  // Bands must not overlap, or a level could be entered and left on the same speed.
  for (size_t k = 1; k < a.speed_thresholds.size(); ++k)
    require(a.speed_thresholds[k - 1] * (1 + a.hysteresis) < a.speed_thresholds[k] * (1 - a.hysteresis),
            "hysteresis bands of neighbouring speed thresholds overlap");
}

int AnnotationConfig::label_count() const {
  return scheme == AnnotationScheme::kActivity ? static_cast<int>(activity.speed_thresholds.size()) + 1 : 2;
}

std::vector<std::string> label_names(const AnnotationConfig& config) {
  if (config.scheme == AnnotationScheme::kWristHeight) return {"non-gesture", "gesture"};
  const int K = config.label_count();
  if (K == 3) return {"rest", "low activity", "high activity"};
  if (K == 2) return {"rest", "active"};
  std::vector<std::string> names{"rest"};
  for (int k = 1; k < K; ++k) names.push_back("activity " + std::to_string(k));
  return names;
}

Eigen::VectorXd wrist_speed(const WorldPose& world, const ArmChain& left, const ArmChain& right, double fps,
                            double smoothing_s) {
  const int F = world.frames;
  Eigen::VectorXd speed = Eigen::VectorXd::Zero(F);
  if (F < 2) return speed;
  int arms = 0;
  for (const ArmChain* arm : {&left, &right}) {
    if (arm->wrist < 0) continue;
    ++arms;
    auto relative = [&](int f) -> Eigen::Vector3d { return world.position(f, arm->wrist) - world.position(f, 0); };
    for (int f = 0; f < F; ++f) {
      const int a = std::max(f - 1, 0), b = std::min(f + 1, F - 1);
      speed(f) += (relative(b) - relative(a)).norm() * fps / (b - a) / arm->length;
    }
  }
  if (arms > 0) speed /= arms;
  // Centred moving average over 2 half + 1 frames ~ smoothing_s (15 fps, 0.2 s: 3 frames), shrinking at the ends
  // (no padding bias).
  const int half = static_cast<int>(std::floor(smoothing_s * fps / 2));
  if (half <= 0) return speed;
  Eigen::VectorXd prefix(F + 1);
  prefix(0) = 0;
  for (int f = 0; f < F; ++f) prefix(f + 1) = prefix(f) + speed(f);
  Eigen::VectorXd smooth(F);
  for (int f = 0; f < F; ++f) {
    const int a = std::max(f - half, 0), b = std::min(f + half + 1, F);
    smooth(f) = (prefix(b) - prefix(a)) / (b - a);
  }
  return smooth;
}

void merge_short_runs(std::vector<int>& labels, int min_frames) {
  while (true) {
    const std::vector<Segment> runs = segments_from_labels(labels);
    if (runs.size() < 2) return;
    size_t shortest = 0;
    for (size_t r = 1; r < runs.size(); ++r)
      if (runs[r].length < runs[shortest].length) shortest = r;
    if (runs[shortest].length >= min_frames) return;
    const Segment& s = runs[shortest];
    const Segment* before = shortest > 0 ? &runs[shortest - 1] : nullptr;
    const Segment* after = shortest + 1 < runs.size() ? &runs[shortest + 1] : nullptr;
    const Segment* into = !after || (before && before->length >= after->length) ? before : after;
    std::fill(labels.begin() + s.start, labels.begin() + s.start + s.length, into->label);
  }
}

std::vector<int> activity_levels(const Eigen::VectorXd& speed, const std::vector<uint8_t>& raised,
                                 const ActivityConfig& config, double fps) {
  const std::vector<double>& thr = config.speed_thresholds;
  const int top = static_cast<int>(thr.size());
  const double h = config.hysteresis;
  const Eigen::Index F = speed.size();
  std::vector<int> labels(static_cast<size_t>(F), 0);
  int level = 0;
  if (F > 0)
    while (level < top && speed(0) > thr[static_cast<size_t>(level)]) ++level;
  for (Eigen::Index f = 0; f < F; ++f) {
    const double v = speed(f);
    while (level < top && v > thr[static_cast<size_t>(level)] * (1 + h)) ++level;
    while (level > 0 && v < thr[static_cast<size_t>(level - 1)] * (1 - h)) --level;
    int label = level;
    if (config.raised_is_active && label == 0 && !raised.empty() && raised[static_cast<size_t>(f)]) label = 1;
    labels[static_cast<size_t>(f)] = label;
  }
  merge_short_runs(labels, static_cast<int>(std::lround(config.min_run_s * fps)));
  return labels;
}

int find_wrist(const Skeleton& sk, bool left) {
  int best = -1, best_depth = std::numeric_limits<int>::max();
  for (int j : sk.real_joints()) {
    const std::string n = lower(sk.joints[static_cast<size_t>(j)].name);
    if (!(contains(n, "hand") || contains(n, "wrist"))) continue;
    if (contains(n, "twist") || contains(n, "thumb") || contains(n, "index") || contains(n, "middle") ||
        contains(n, "ring") || contains(n, "pinky") || contains(n, "finger") || contains(n, "end"))
      continue;
    if (side_of(sk.joints[static_cast<size_t>(j)].name) != (left ? 1 : -1)) continue;
    const int d = depth_of(sk, j);
    if (d < best_depth) {
      best = j;
      best_depth = d;
    }
  }
  return best;
}

ArmChain make_arm_chain(const Skeleton& sk, int wrist) {
  ArmChain arm;
  arm.wrist = wrist;
  // Walk up: the first ancestor named like an upper arm ("arm" but not fore/lower/twist), else grandparent.
  int j = sk.joints[static_cast<size_t>(wrist)].parent;
  for (int steps = 0; j >= 0 && steps < 6; ++steps, j = sk.joints[static_cast<size_t>(j)].parent) {
    const std::string n = lower(sk.joints[static_cast<size_t>(j)].name);
    if ((contains(n, "arm") || contains(n, "upperarm") || contains(n, "humerus")) && !contains(n, "fore") &&
        !contains(n, "lower") && !contains(n, "twist") && !contains(n, "elbow")) {
      arm.shoulder = j;
      break;
    }
  }
  if (arm.shoulder < 0) {
    const int p = sk.joints[static_cast<size_t>(wrist)].parent;
    arm.shoulder = p >= 0 && sk.joints[static_cast<size_t>(p)].parent >= 0 ? sk.joints[static_cast<size_t>(p)].parent : p;
  }
  for (int k = wrist; k != arm.shoulder && k >= 0; k = sk.joints[static_cast<size_t>(k)].parent)
    arm.length += sk.joints[static_cast<size_t>(k)].offset.norm();
  return arm;
}

std::vector<Segment> segments_from_labels(const std::vector<int>& labels) {
  std::vector<Segment> segs;
  for (size_t f = 0; f < labels.size(); ++f) {
    if (segs.empty() || segs.back().label != labels[f])
      segs.push_back({labels[f], static_cast<int>(f), 0});
    ++segs.back().length;
  }
  return segs;
}

Annotation annotate(const Motion& motion, const AnnotationConfig& config, const std::string& source) {
  try {
    config.check();
  } catch (const std::invalid_argument& e) {
    throw InputError(source, e.what());
  }
  const Skeleton& sk = motion.skeleton;
  Annotation a;
  auto pick = [&](const std::string& name, bool left) {
    if (!name.empty()) {
      const int j = sk.find(name);
      if (j < 0) throw InputError(source, "wrist joint '" + name + "' is not in the skeleton");
      return j;
    }
    return find_wrist(sk, left);
  };
  const int lw = pick(config.left_wrist, true), rw = pick(config.right_wrist, false);
  if (lw < 0 && rw < 0)
    throw InputError(source, "no wrist joint found (expected names with Hand/Wrist and Left/Right; pass them explicitly)");
  if (lw >= 0) a.left = make_arm_chain(sk, lw);
  if (rw >= 0) a.right = make_arm_chain(sk, rw);
  for (const ArmChain* arm : {&a.left, &a.right})
    if (arm->wrist >= 0 && !(arm->length > 0))
      throw InputError(source, "arm of '" + sk.joints[static_cast<size_t>(arm->wrist)].name + "' has zero rest length");

  const WorldPose world = forward_kinematics(sk, decode(motion));
  const int F = motion.frames();
  const int up = config.up_axis;
  a.lift = Eigen::MatrixXd::Constant(F, 2, std::numeric_limits<double>::quiet_NaN());
  a.labels.assign(static_cast<size_t>(F), kNonGesture);
  std::vector<uint8_t> raised_frames(static_cast<size_t>(F), 0);
  for (int f = 0; f < F; ++f) {
    bool raised = false;
    int col = 0;
    for (const ArmChain* arm : {&a.left, &a.right}) {
      if (arm->wrist >= 0) {
        const double wrist = world.position(f, arm->wrist)[up];
        const double shoulder = world.position(f, arm->shoulder)[up];
        const double lift = (wrist - (shoulder - arm->length)) / arm->length;
        a.lift(f, col) = lift;
        raised = raised || lift > config.threshold;
      }
      ++col;
    }
    a.labels[static_cast<size_t>(f)] = raised ? kGesture : kNonGesture;
    raised_frames[static_cast<size_t>(f)] = raised;
  }
  const double fps = motion.fps();
  a.wrist_speed = wrist_speed(world, a.left, a.right, fps, config.activity.smoothing_s);
  if (config.scheme == AnnotationScheme::kActivity)
    a.labels = activity_levels(a.wrist_speed, raised_frames, config.activity, fps);
  a.segments = segments_from_labels(a.labels);
  return a;
}

}  // namespace coverbal::motion
