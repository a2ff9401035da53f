// SPDX-License-Identifier: GPL-3.0-or-later
// Rotations, forward kinematics and resampling.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/rotation.h"
#include "test_support.h"
#include "portable_random.h"

using namespace coverbal::motion;

namespace {
constexpr double kPi = 3.14159265358979323846;

double rotation_distance(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

Motion chain_motion() {
  // Root at origin with 6 channels (XYZ positions, ZYX rotations), one child 10 units up X, end site 5 up.
  return parse_bvh(
      "HIERARCHY\nROOT Root\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " JOINT Elbow\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  End Site\n  {\n   OFFSET 5 0 0\n  }\n }\n}\nMOTION\nFrames: 3\nFrame Time: 0.5\n"
      "0 0 0 0 0 0 0 0 0\n"
      "1 2 3 90 0 0 0 0 0\n"
      "0 0 0 90 0 0 -90 0 0\n");
}
}  // namespace

TEST(Rotation, EulerRoundTripEveryOrder) {
  std::mt19937 rng(7);
  coverbal::testing::uniform_real_distribution<double> ang(-179.0, 179.0), mid(-85.0, 85.0);
  const std::array<int, 3> orders[] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (const auto& axes : orders) {
    for (int t = 0; t < 200; ++t) {
      const Eigen::Vector3d deg(ang(rng), mid(rng), ang(rng));
      const Eigen::Quaterniond q = euler_to_quaternion(axes, deg);
      const Eigen::Vector3d back = quaternion_to_euler(q, axes, deg);
      EXPECT_LT((back - deg).cwiseAbs().maxCoeff(), 1e-7) << axes[0] << axes[1] << axes[2];
      // And from a zero hint, the same rotation (perhaps the other solution).
      EXPECT_LT(rotation_distance(euler_to_quaternion(axes, quaternion_to_euler(q, axes)), q), 1e-9);
    }
  }
}

TEST(Rotation, EulerMatchesHandComputedMatrix) {
  // Z then X, intrinsic: R = Rz(90) Rx(90) maps +Y to +Z... check on vectors.
  const Eigen::Quaterniond q = euler_to_quaternion({2, 0, 1}, Eigen::Vector3d(90, 90, 0));
  const Eigen::Vector3d y = q * Eigen::Vector3d::UnitY();
  // Rx(90): Y -> Z; Rz(90): Z -> Z.
  EXPECT_LT((y - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  const Eigen::Vector3d x = q * Eigen::Vector3d::UnitX();
  // Rx(90): X -> X; Rz(90): X -> Y.
  EXPECT_LT((x - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(Rotation, EulerContinuityAcrossWrap) {
  const std::array<int, 3> axes{2, 1, 0};
  Eigen::Vector3d prev(170, 10, -20);
  for (double a = 170; a < 400; a += 7) {
    const Eigen::Vector3d truth(a, 10, -20);
    const Eigen::Vector3d got = quaternion_to_euler(euler_to_quaternion(axes, truth), axes, prev);
    EXPECT_LT((got - truth).cwiseAbs().maxCoeff(), 1e-7) << a;  // no jump back to -180
    prev = got;
  }
}

TEST(Rotation, ExpMapRoundTripAndContinuity) {
  std::mt19937 rng(3);
  coverbal::testing::normal_distribution<double> n(0, 1);
  for (int t = 0; t < 100; ++t) {
    const Eigen::Vector3d v = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized() * (0.1 + 3.0 * t / 100.0);
    const Eigen::Quaterniond q = expmap_to_quaternion(v);
    EXPECT_LT((quaternion_to_expmap(q) - v).norm(), 1e-9);
    EXPECT_LT(rotation_distance(expmap_to_quaternion(quaternion_to_expmap(q)), q), 1e-10);
  }
  // A rotation growing past pi about one axis stays continuous with expmap_nearest.
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  for (double th = 0.0; th < 2.5 * kPi; th += 0.1) {
    const Eigen::Vector3d v = expmap_nearest(quaternion_to_expmap(expmap_to_quaternion(Eigen::Vector3d(0, 0, th))), prev);
    EXPECT_NEAR(v.z(), th, 1e-9);
    prev = v;
  }
}

TEST(Kinematics, ForwardKinematicsMatchesHandComputedPoses) {
  const Motion m = chain_motion();
  const WorldPose w = forward_kinematics(m.skeleton, decode(m));
  // Frame 0: rest. Elbow at (10,0,0), tip at (15,0,0).
  EXPECT_LT((w.position(0, 1) - Eigen::Vector3d(10, 0, 0)).norm(), 1e-12);
  EXPECT_LT((w.position(0, 2) - Eigen::Vector3d(15, 0, 0)).norm(), 1e-12);
  // Frame 1: root at (1,2,3), rotated 90 about Z: +X -> +Y.
  EXPECT_LT((w.position(1, 0) - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_LT((w.position(1, 1) - Eigen::Vector3d(1, 12, 3)).norm(), 1e-12);
  EXPECT_LT((w.position(1, 2) - Eigen::Vector3d(1, 17, 3)).norm(), 1e-12);
  // Frame 2: root +90 Z, elbow -90 Z: tip continues along +X from the elbow at (0,10,0).
  EXPECT_LT((w.position(2, 1) - Eigen::Vector3d(0, 10, 0)).norm(), 1e-12);
  EXPECT_LT((w.position(2, 2) - Eigen::Vector3d(5, 10, 0)).norm(), 1e-12);
}

TEST(Kinematics, EncodeInvertsDecode) {
  const Motion m = chain_motion();
  const LocalPose p = decode(m);
  const Motion::RowMatrix ch = encode(m.skeleton, p);
  EXPECT_LT((ch - m.channels).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Kinematics, ResampleKeepsDurationAndEndpoints) {
  Motion m = chain_motion();
  m.channels.resize(121, 9);  // 2 s at 60 fps
  m.frame_time = 1.0 / 60.0;
  for (int f = 0; f < 121; ++f)
    for (int c = 0; c < 9; ++c) m.channels(f, c) = 40.0 * std::sin(0.05 * f + c);
  for (double fps : {15.0, 24.0, 29.97, 60.0, 120.0}) {
    const Motion r = resample(m, fps);
    const double dur_in = (m.frames() - 1) * m.frame_time;
    const double dur_out = (r.frames() - 1) * r.frame_time;
    EXPECT_LE(dur_out, dur_in + 1e-9) << fps;
    EXPECT_GT(dur_out, dur_in - r.frame_time) << fps;  // within one output frame
    const LocalPose a = decode(m), b = decode(r);
    for (int j = 0; j < a.joints; ++j) EXPECT_LT(rotation_distance(a.rotation(0, j), b.rotation(0, j)), 1e-9);
    if (std::abs(fps - 15.0) < 1e-9 || std::abs(fps - 60.0) < 1e-9 || std::abs(fps - 120.0) < 1e-9) {
      for (int j = 0; j < a.joints; ++j)  // the last frame lands exactly on the input's last frame
        EXPECT_LT(rotation_distance(a.rotation(a.frames - 1, j), b.rotation(b.frames - 1, j)), 1e-9) << fps;
    }
  }
  // 60 -> 15 picks every 4th frame exactly.
  const Motion r15 = resample(m, 15.0);
  EXPECT_EQ(r15.frames(), 31);
  const WorldPose wa = forward_kinematics(m.skeleton, decode(m)), wb = forward_kinematics(r15.skeleton, decode(r15));
  for (int k = 0; k < r15.frames(); ++k) EXPECT_LT((wa.position(4 * k, 2) - wb.position(k, 2)).norm(), 1e-9);
  // Halfway frames are the slerp midpoint (120 fps).
  const Motion r120 = resample(m, 120.0);
  EXPECT_EQ(r120.frames(), 241);
  const LocalPose a = decode(m), c = decode(r120);
  EXPECT_LT(rotation_distance(c.rotation(1, 1), slerp(a.rotation(0, 1), a.rotation(1, 1), 0.5)), 1e-9);
}

TEST(KinematicsRealData, ZeggsForwardKinematicsGivesAnUprightSpeaker) {
  COVERBAL_REQUIRE_SHARED(path, "zeggs/001_Neutral_0.bvh");
  const Motion m = read_bvh(path);
  const WorldPose w = forward_kinematics(m.skeleton, decode(m));
  const auto& sk = m.skeleton;
  const int hips = sk.find("Hips"), neck = sk.find("Spine3"), rh = sk.find("RightHand"), lh = sk.find("LeftHand");
  const int ra = sk.find("RightArm"), la = sk.find("LeftArm");
  double min_torso = 1e9, max_torso = 0, max_arm_err = 0;
  const double rarm = sk.joints[static_cast<size_t>(sk.find("RightForeArm"))].offset.norm() + sk.joints[static_cast<size_t>(rh)].offset.norm();
  for (int f = 0; f < m.frames(); f += 10) {
    const double torso = w.position(f, neck).y() - w.position(f, hips).y();  // Y up, centimetres
    min_torso = std::min(min_torso, torso);
    max_torso = std::max(max_torso, torso);
    // Wrists never further from the shoulder than the arm is long.
    max_arm_err = std::max(max_arm_err, (w.position(f, rh) - w.position(f, ra)).norm() - rarm);
    EXPECT_LT((w.position(f, lh) - w.position(f, la)).norm(), rarm * 1.2);
  }
  EXPECT_GT(min_torso, 20.0);   // the spine stays above the hips, in centimetres
  EXPECT_LT(max_torso, 80.0);
  EXPECT_LT(max_arm_err, 1e-6);
  // Hips about a metre above the floor (centimetre units, Y up).
  EXPECT_GT(w.position(0, hips).y(), 60.0);
  EXPECT_LT(w.position(0, hips).y(), 140.0);
}
