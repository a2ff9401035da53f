// SPDX-License-Identifier: GPL-3.0-or-later
// Automatic gesture annotation and wrist finding.
#include <cmath>

#include <gtest/gtest.h>

#include "common/error.h"
#include "motion/annotation.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "test_support.h"

using namespace coverbal;
using namespace coverbal::motion;

namespace {
// A T-less body: arms hang along -Y from the shoulders (bone offsets point down), Y up, units metres.
Motion arm_take(int frames, const std::vector<double>& right_shoulder_deg) {
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " JOINT Chest\n {\n  OFFSET 0 0.5 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  JOINT RightArm\n  {\n   OFFSET -0.2 0 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   JOINT RightForeArm\n   {\n    OFFSET 0 -0.3 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "    JOINT RightHand\n    {\n     OFFSET 0 -0.3 0\n     CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "     End Site\n     {\n      OFFSET 0 -0.1 0\n     }\n    }\n   }\n  }\n"
      "  JOINT LeftArm\n  {\n   OFFSET 0.2 0 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   JOINT LeftForeArm\n   {\n    OFFSET 0 -0.3 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "    JOINT LeftHand\n    {\n     OFFSET 0 -0.3 0\n     CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "     End Site\n     {\n      OFFSET 0 -0.1 0\n     }\n    }\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0666666667\n";
  for (int f = 0; f < frames; ++f) {
    // root (6) + chest (3) + right arm raised about Z by the given angle (swings the arm sideways/up)
    text += "0 0 0 0 0 0 0 0 0 " + std::to_string(-right_shoulder_deg[static_cast<size_t>(f)]) + " 0 0";
    text += " 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n";
  }
  return parse_bvh(text, "arm.bvh");
}
}  // namespace

TEST(Annotation, WristCrossingThresholdAtKnownFrames) {
  // Right arm angle from the hanging position: lift = 1 - cos(angle). Threshold 0.25 -> angle > 41.41 deg.
  std::vector<double> angle(40);
  for (int f = 0; f < 40; ++f) angle[static_cast<size_t>(f)] = (f >= 10 && f < 25) ? 60.0 : 20.0;
  angle[30] = 41.0;  // just below
  angle[31] = 42.0;  // just above
  const Motion m = arm_take(40, angle);
  const Annotation a = annotate(m);
  for (int f = 0; f < 40; ++f) {
    const bool expect = (f >= 10 && f < 25) || f == 31;
    EXPECT_EQ(a.labels[static_cast<size_t>(f)], expect ? kGesture : kNonGesture) << f;
    EXPECT_NEAR(a.lift(f, 1), 1.0 - std::cos(angle[static_cast<size_t>(f)] * M_PI / 180.0), 1e-9);
    EXPECT_NEAR(a.lift(f, 0), 0.0, 1e-9);
  }
  ASSERT_EQ(a.segments.size(), 5u);
  EXPECT_EQ(a.segments[1].label, kGesture);
  EXPECT_EQ(a.segments[1].start, 10);
  EXPECT_EQ(a.segments[1].length, 15);
  EXPECT_EQ(a.segments[3].start, 31);
  EXPECT_EQ(a.segments[3].length, 1);
  // A stricter threshold moves the crossing.
  AnnotationConfig strict;
  strict.threshold = 0.6;  // 1 - cos(60) = 0.5 < 0.6
  const Annotation b = annotate(m, strict);
  for (int l : b.labels) EXPECT_EQ(l, kNonGesture);
}

TEST(Annotation, IndependentOfUnitsAndBodySize) {
  std::vector<double> angle(20);
  for (int f = 0; f < 20; ++f) angle[static_cast<size_t>(f)] = 3.0 * f;
  Motion m = arm_take(20, angle);
  const Annotation a = annotate(m);
  for (auto& j : m.skeleton.joints) j.offset *= 100.0;  // metres -> centimetres
  const Annotation b = annotate(m);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_LT((a.lift.col(1) - b.lift.col(1)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Annotation, FindsWristsInCommonRigNamings) {
  auto skeleton_with = [](const std::vector<std::string>& chain_left, const std::vector<std::string>& chain_right) {
    Skeleton sk;
    sk.joints.push_back({"root", -1, Eigen::Vector3d::Zero(), {}, 0, false});
    for (const auto* chain : {&chain_left, &chain_right}) {
      int parent = 0;
      for (const auto& n : *chain) {
        sk.joints.push_back({n, parent, Eigen::Vector3d(0, -1, 0), {Channel::Zrotation, Channel::Xrotation, Channel::Yrotation}, 0, false});
        parent = static_cast<int>(sk.joints.size()) - 1;
      }
    }
    sk.assign_channel_columns();
    return sk;
  };
  struct Case {
    std::vector<std::string> left, right;
    std::string lw, rw, lshoulder;
  } cases[] = {
      {{"LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1"},
       {"RightShoulder", "RightArm", "RightForeArm", "RightHand", "RightHandThumb1"}, "LeftHand", "RightHand", "LeftArm"},
      {{"mixamorig:LeftShoulder", "mixamorig:LeftArm", "mixamorig:LeftForeArm", "mixamorig:LeftHand"},
       {"mixamorig:RightShoulder", "mixamorig:RightArm", "mixamorig:RightForeArm", "mixamorig:RightHand"},
       "mixamorig:LeftHand", "mixamorig:RightHand", "mixamorig:LeftArm"},
      {{"b_l_shoulder", "b_l_arm", "b_l_arm_twist", "b_l_forearm", "b_l_wrist_twist", "b_l_wrist"},
       {"b_r_shoulder", "b_r_arm", "b_r_arm_twist", "b_r_forearm", "b_r_wrist_twist", "b_r_wrist"}, "b_l_wrist", "b_r_wrist",
       "b_l_arm"},
      {{"shoulder.L", "upper_arm.L", "forearm.L", "hand.L"}, {"shoulder.R", "upper_arm.R", "forearm.R", "hand.R"}, "hand.L",
       "hand.R", "upper_arm.L"},
  };
  for (const auto& c : cases) {
    const Skeleton sk = skeleton_with(c.left, c.right);
    const int lw = find_wrist(sk, true), rw = find_wrist(sk, false);
    ASSERT_GE(lw, 0) << c.lw;
    ASSERT_GE(rw, 0) << c.rw;
    EXPECT_EQ(sk.joints[static_cast<size_t>(lw)].name, c.lw);
    EXPECT_EQ(sk.joints[static_cast<size_t>(rw)].name, c.rw);
    const ArmChain arm = make_arm_chain(sk, lw);
    EXPECT_EQ(sk.joints[static_cast<size_t>(arm.shoulder)].name, c.lshoulder);
  }
}

TEST(Annotation, NoWristIsAClearError) {
  const Motion m = parse_bvh("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xrotation Yrotation Zrotation\n"
                             " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n");
  try {
    annotate(m, {}, "nowrist.bvh");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nowrist.bvh: no wrist joint found"), std::string::npos) << e.what();
  }
  AnnotationConfig named;
  named.right_wrist = "Missing";
  EXPECT_THROW(annotate(m, named, "x.bvh"), InputError);
}

TEST(AnnotationRealData, ZeggsTakesHaveGestureAndRestSegments) {
  COVERBAL_REQUIRE_SHARED(path, "zeggs/001_Neutral_0.bvh");
  const Motion m = resample(read_bvh(path), 15.0);
  const Annotation a = annotate(m);
  EXPECT_EQ(m.skeleton.joints[static_cast<size_t>(a.left.wrist)].name, "LeftHand");
  EXPECT_EQ(m.skeleton.joints[static_cast<size_t>(a.right.wrist)].name, "RightHand");
  int gesture_segments = 0, rest_segments = 0, gesture_frames = 0;
  for (const auto& s : a.segments) {
    (s.label == kGesture ? gesture_segments : rest_segments)++;
    if (s.label == kGesture) gesture_frames += s.length;
  }
  // The paper reports tens of segments of each kind for a few minutes of speech; a neutral monologue has both.
  EXPECT_GE(gesture_segments, 10);
  EXPECT_GE(rest_segments, 10);
  const double share = static_cast<double>(gesture_frames) / m.frames();
  EXPECT_GT(share, 0.2);
  EXPECT_LT(share, 0.9);
}

// ---- activity scheme ----

TEST(WristSpeed, MatchesTheArcSpeedOfASwingingArm) {
  // Right arm swings at a constant 3 deg per frame from 0 to 90 deg: the wrist runs on a circle of radius
  // L = 0.6 = the arm length about the shoulder, so the central-difference chord speed over two frames is
  // 2 L sin(3 deg) / (2 dt) / L = sin(3 deg) / dt arm lengths per second. The left arm is still: the mean is half.
  const int F = 31;
  std::vector<double> angle(F);
  for (int f = 0; f < F; ++f) angle[static_cast<size_t>(f)] = 3.0 * f;
  const Motion m = arm_take(F, angle);
  const Annotation a = annotate(m);  // computes the smoothed speed whatever the scheme
  const WorldPose world = forward_kinematics(m.skeleton, decode(m));
  const Eigen::VectorXd raw = wrist_speed(world, a.left, a.right, m.fps(), 0.0);
  const double expected = std::sin(3.0 * M_PI / 180.0) * m.fps() / 2;
  for (int f = 1; f < F - 1; ++f) EXPECT_NEAR(raw(f), expected, 1e-6) << f;
  // One-sided at the ends: the chord of one step, over one frame time.
  EXPECT_NEAR(raw(0), 2 * std::sin(1.5 * M_PI / 180.0) * m.fps() / 2, 1e-6);
  // Smoothing is a centred average and keeps a constant speed (away from the ends).
  EXPECT_NEAR(a.wrist_speed(F / 2), expected, 1e-6);
}

TEST(WristSpeed, IgnoresTheRootTranslation) {
  std::vector<double> angle(20, 10.0);
  Motion m = arm_take(20, angle);
  for (int f = 0; f < 20; ++f) m.channels(f, 0) = 0.5 * f;  // the whole body walks sideways
  const Annotation a = annotate(m);
  EXPECT_LT(a.wrist_speed.cwiseAbs().maxCoeff(), 1e-9);
}

TEST(ActivityLevels, HysteresisKeepsALevelInsideItsBand) {
  ActivityConfig c;
  c.speed_thresholds = {1.0, 3.0};
  c.hysteresis = 0.2;  // level 1 is entered above 1.2 and left below 0.8
  c.min_run_s = 0;
  Eigen::VectorXd v(10);
  v << 0.5, 1.1, 1.3, 0.9, 1.1, 0.85, 0.7, 3.7, 2.5, 2.3;  // level 2: above 3.6, below 2.4
  const std::vector<int> got = activity_levels(v, {}, c, 15);
  const std::vector<int> expect = {0, 0, 1, 1, 1, 1, 0, 2, 2, 1};
  EXPECT_EQ(got, expect);
  // Without hysteresis the same track flickers.
  c.hysteresis = 0;
  const std::vector<int> plain = {0, 1, 1, 0, 1, 0, 0, 2, 1, 1};
  EXPECT_EQ(activity_levels(v, {}, c, 15), plain);
}

TEST(ActivityLevels, ARaisedWristIsNeverRest) {
  ActivityConfig c;
  c.min_run_s = 0;
  Eigen::VectorXd v = Eigen::VectorXd::Zero(4);
  EXPECT_EQ(activity_levels(v, {0, 1, 1, 0}, c, 15), (std::vector<int>{0, 1, 1, 0}));
  c.raised_is_active = false;
  EXPECT_EQ(activity_levels(v, {0, 1, 1, 0}, c, 15), (std::vector<int>{0, 0, 0, 0}));
}

TEST(ActivityLevels, ShortRunsMergeIntoTheLongerNeighbour) {
  std::vector<int> l = {0, 0, 0, 0, 2, 1, 1, 1, 1, 1, 1, 0, 0};
  merge_short_runs(l, 3);
  // The 1-frame run of 2 joins the longer run of 1s; then the 2-frame run of 0s at the end joins the 1s too.
  EXPECT_EQ(l, (std::vector<int>{0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1}));
  std::vector<int> single = {1, 0};
  merge_short_runs(single, 5);  // the first of equally short runs goes first; one run is always left
  EXPECT_EQ(single, (std::vector<int>{0, 0}));
  std::vector<int> empty;
  merge_short_runs(empty, 3);
  EXPECT_TRUE(empty.empty());
}

TEST(ActivityAnnotation, RestSwingAndHoldGetTheirLevels) {
  // 20 frames still and down, 13 frames swinging up fast (9 deg/frame = 2.35 arm lengths/s for the right wrist,
  // 1.17 averaged with the still left arm: above 0.75 (1 + 0.2)), 27 frames held up at 117 deg (raised, still).
  std::vector<double> angle;
  for (int f = 0; f < 20; ++f) angle.push_back(0);
  for (int f = 0; f < 13; ++f) angle.push_back(9.0 * (f + 1));
  for (int f = 0; f < 27; ++f) angle.push_back(117);
  const Motion m = arm_take(60, angle);
  AnnotationConfig config;
  config.scheme = AnnotationScheme::kActivity;
  const Annotation a = annotate(m, config);
  EXPECT_EQ(config.label_count(), 3);
  EXPECT_EQ(label_names(config), (std::vector<std::string>{"rest", "low activity", "high activity"}));
  for (int f = 0; f < 18; ++f) EXPECT_EQ(a.labels[static_cast<size_t>(f)], 0) << f;
  for (int f = 22; f < 31; ++f) EXPECT_EQ(a.labels[static_cast<size_t>(f)], 2) << f;
  for (int f = 37; f < 60; ++f) EXPECT_EQ(a.labels[static_cast<size_t>(f)], 1) << f;  // held up: not rest
  for (const Segment& s : a.segments) EXPECT_GE(s.length, 6);  // min_run_s 0.4 s at 15 fps
}

TEST(ActivityAnnotation, BadConfigurationIsAnInputErrorNamingTheFile) {
  const Motion m = arm_take(3, {0, 0, 0});
  AnnotationConfig config;
  config.scheme = AnnotationScheme::kActivity;
  config.activity.speed_thresholds = {0.5, 0.4};
  try {
    annotate(m, config, "take.bvh");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("take.bvh"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ascending"), std::string::npos) << e.what();
  }
  config.activity.speed_thresholds = {0.5, 0.6};  // 0.5 * 1.2 > 0.6 * 0.8: bands overlap
  EXPECT_THROW(annotate(m, config, "take.bvh"), InputError);
  config.activity.speed_thresholds = {};
  EXPECT_THROW(annotate(m, config, "take.bvh"), InputError);
  EXPECT_EQ(parse_annotation_scheme("activity"), AnnotationScheme::kActivity);
  EXPECT_THROW(parse_annotation_scheme("speed"), std::invalid_argument);
}

TEST(ActivityAnnotationRealData, LevelsAreBalancedOnTheCalibrationTake) {
  // The default thresholds are the rounded tertiles of the motion-only take: every level holds a fair share.
  COVERBAL_REQUIRE_SHARED(path, "zeggs/002_Neutral_1_motion_only.bvh");
  const Motion m = resample(read_bvh(path), 15.0);
  AnnotationConfig config;
  config.scheme = AnnotationScheme::kActivity;
  const Annotation a = annotate(m, config);
  std::vector<int> count(3, 0);
  for (int l : a.labels) ++count[static_cast<size_t>(l)];
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(count[static_cast<size_t>(k)], m.frames() / 6) << k;
    EXPECT_LT(count[static_cast<size_t>(k)], m.frames() / 2) << k;
  }
}
