// SPDX-License-Identifier: GPL-3.0-or-later
// Automatic gesture annotation (Chiu & Marsella 2014, section 3.2): a frame is "gesture" when at least one
// wrist is raised above a threshold, else "non-gesture"; runs of equal labels are the motion segments.
//
// The threshold is relative to the skeleton so it works for any speaker and unit. For each arm,
//   lift(t) = (wrist_up(t) - (shoulder_up(t) - L)) / L,
// where shoulder is the upper-arm joint, L the arm's rest length (upper arm + forearm) and `_up` the world
// coordinate along the up axis. lift = 0 with the arm hanging straight down, 1 with the wrist at shoulder
// height (the wrist raised by one arm length, e.g. arm horizontal), 2 straight up. It follows
// the shoulder, so leaning and shrugging do not fake gestures. See docs/annotation.md for the default.
//
// A second scheme, "activity", labels the amount of arm motion instead (K = thresholds + 1 labels, e.g. rest /
// low activity / high activity). It exists because wrist height on real takes is nearly "is the speaker
// talking", which speech features predict without saying anything about how the arms move, whereas speech
// loudness does follow wrist speed. Per frame,
//   speed(t) = mean over arms of |d/dt (wrist(t) - root(t))| / L        (arm lengths per second)
// (central differences, the root's translation removed, then a centred moving average over smoothing_s); the
// level rises past threshold k when speed > t_k (1 + h) and falls below it when speed < t_k (1 - h)
// (hysteresis h), a raised wrist (lift > threshold) is never "rest" (a held gesture), and runs shorter than
// min_run_s are merged into a neighbour.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "motion/kinematics.h"
#include "motion/skeleton.h"

namespace coverbal::motion {

enum GestureLabel : int { kNonGesture = 0, kGesture = 1 };

enum class AnnotationScheme {
  kWristHeight,  // the paper's: gesture iff a wrist is raised (K = 2)
  kActivity,     // levels of wrist speed (K = speed_thresholds + 1)
};

// The schemes, listed once: the CLI's help, the Python module and the add-on's menu read this list.
struct AnnotationSchemeInfo {
  AnnotationScheme scheme;
  const char* name;         // on the command line, in model files and in Python: "wrist-height"
  const char* title;        // short, for menus: "Gesture / Rest"
  const char* description;  // one sentence
};
const std::vector<AnnotationSchemeInfo>& annotation_schemes();  // the default scheme first
const char* annotation_scheme_name(AnnotationScheme scheme);          // "wrist-height", "activity"
AnnotationScheme parse_annotation_scheme(const std::string& name);    // throws std::invalid_argument
std::string annotation_scheme_names(const char* separator = ", ");    // "wrist-height, activity"

struct ActivityConfig {
  // Level boundaries in arm lengths per second, strictly ascending. The defaults are the tertiles (0.21, 0.74)
  // of the smoothed speed on the motion-only ZEGGS take, rounded (docs/annotation.md).
  std::vector<double> speed_thresholds = {0.2, 0.75};
  double smoothing_s = 0.2;   // centred moving average of the speed
  double hysteresis = 0.2;    // fraction of a threshold
  double min_run_s = 0.4;     // shorter runs are merged into a neighbour
  bool raised_is_active = true;  // a raised wrist (lift > AnnotationConfig::threshold) is at least level 1
};

struct AnnotationConfig {
  AnnotationScheme scheme = AnnotationScheme::kWristHeight;
  // lift above which a wrist counts as raised (fraction of the arm length above hanging straight down).
  // 0.25 is justified on the ZEGGS takes in docs/annotation.md.
  double threshold = 0.25;
  std::string left_wrist;   // empty: found by name (Hand/Wrist with a left marker)
  std::string right_wrist;  // empty: found by name
  int up_axis = 1;          // BVH: Y up
  ActivityConfig activity;  // used by the activity scheme

  void check() const;       // throws std::invalid_argument
  int label_count() const;  // K
};

// Names of the K labels of a scheme, index = label: {"non-gesture", "gesture"}; activity with 2 thresholds:
// {"rest", "low activity", "high activity"}; other K: "rest", "activity 1", ..., "activity K-1".
std::vector<std::string> label_names(const AnnotationConfig& config);

// A run of equal labels: frames [start, start + length).
struct Segment {
  int label = 0;
  int start = 0;
  int length = 0;
};

// The joints of one arm used by the annotation.
struct ArmChain {
  int wrist = -1;
  int shoulder = -1;      // upper-arm joint (where the arm pivots)
  double length = 0;      // rest length shoulder -> wrist along the chain
};

struct Annotation {
  std::vector<int> labels;       // [F] in [0, K): wrist height: 0 = non-gesture, 1 = gesture; activity: level
  Eigen::MatrixXd lift;          // [F][2]: columns left, right (NaN for a missing arm)
  Eigen::VectorXd wrist_speed;   // [F] smoothed speed (arm lengths/s, definition above), whatever the scheme
  std::vector<Segment> segments;
  ArmChain left, right;
};

// Finds a wrist by name: a joint whose name contains "hand" or "wrist" (not a finger or twist bone), on the
// given side ("left"/"right", or an l/r token such as `b_l_wrist`, `hand.L`, `mixamorig:LeftHand`), the one
// closest to the root. Returns -1 if none.
int find_wrist(const Skeleton& skeleton, bool left);
// Builds the arm chain for a wrist joint (upper arm found by name, else the wrist's grandparent).
ArmChain make_arm_chain(const Skeleton& skeleton, int wrist);

// Annotates every frame of `motion` (resample first for another frame rate). Throws InputError naming
// `source` if no wrist can be found.
Annotation annotate(const Motion& motion, const AnnotationConfig& config = {}, const std::string& source = "");

// Runs of equal labels.
std::vector<Segment> segments_from_labels(const std::vector<int>& labels);

// The smoothed wrist speed [F] of `world` (definition above) at `fps` for the given arms (a missing arm has
// wrist -1). smoothing_s <= 0: no smoothing.
Eigen::VectorXd wrist_speed(const WorldPose& world, const ArmChain& left, const ArmChain& right, double fps,
                            double smoothing_s);

// Activity levels [F] from a speed track (and raised flags [F], may be empty): hysteresis, the raised rule and the
// minimum run length of `config` at `fps`.
std::vector<int> activity_levels(const Eigen::VectorXd& speed, const std::vector<uint8_t>& raised,
                                 const ActivityConfig& config, double fps);

// Merges every run shorter than min_frames into a neighbour (the longer one; ties: the earlier), shortest first,
// until every run has at least min_frames or a single run is left.
void merge_short_runs(std::vector<int>& labels, int min_frames);

}  // namespace coverbal::motion
