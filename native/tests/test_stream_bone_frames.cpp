// SPDX-License-Identifier: GPL-3.0-or-later
// Poses as named bones (stream/bone_frames.h) with the bundled demo model: in the humanoid space, on the capture's
// own poses, each arm and spine bone's rotation composed down its mapped chain turns its T-pose direction onto where
// the skeleton's bone points (forward kinematics, mirrored into Unity's frame); the skeleton space is the local
// rotations; bone maps parse and refuse bad lines, joints and names.
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "model/coverbal_model.h"
#include "model/generation.h"
#include "motion/kinematics.h"
#include "motion/pose_vector.h"
#include "stream/bone_frames.h"
#include "demo_data.h"
#include "test_support.h"

using coverbal::model::CoverbalModel;
using coverbal::testing::demo;
using coverbal::testing::jfk;
using coverbal::stream::BoneFrames;
using coverbal::stream::BonePose;
using coverbal::stream::BoneSpace;
namespace motion = coverbal::motion;

namespace {

Eigen::Vector3d mirror(const Eigen::Vector3d& v) { return {-v.x(), v.y(), v.z()}; }

TEST(StreamBoneFrames, HumanoidRotationsPointTheBonesWhereTheSkeletonsPoint) {
  const CoverbalModel& m = demo();
  const coverbal::stream::BoneMap map = coverbal::stream::bone_map("vmc", m);
  const BoneFrames frames(m, map, BoneSpace::kHumanoid);
  ASSERT_EQ(frames.bones(), 12U);
  const motion::Skeleton& s = m.base.skeleton;
  // Each mapped bone's nearest mapped ancestor, found here from the skeleton.
  std::vector<int> parent(map.bones.size(), -1);
  for (std::size_t b = 0; b < map.bones.size(); ++b)
    for (int p = s.joints[static_cast<std::size_t>(s.find(map.bones[b].first))].parent; p >= 0 && parent[b] < 0;
         p = s.joints[static_cast<std::size_t>(p)].parent)
      for (std::size_t a = 0; a < map.bones.size(); ++a)
        if (s.find(map.bones[a].first) == p) parent[b] = static_cast<int>(a);
  // (sent name, joint, its only child)
  const std::vector<std::array<std::string, 3>> chain{{"RightUpperArm", "RightArm", "RightForeArm"},
                                                      {"RightLowerArm", "RightForeArm", "RightHand"},
                                                      {"LeftUpperArm", "LeftArm", "LeftForeArm"},
                                                      {"LeftLowerArm", "LeftForeArm", "LeftHand"},
                                                      {"Chest", "Spine2", "Spine3"}};
  std::vector<BonePose> out;
  double largest_turn = 0;
  for (const Eigen::Index row : std::vector<Eigen::Index>{0, 50, 400, 1000, m.training_poses.rows() - 1}) {
    const Eigen::VectorXd pose = m.training_poses.row(row).transpose();
    frames.convert(pose.data(), out);
    const motion::Motion one = coverbal::model::motion_from_poses(m, pose.transpose(), m.fps);
    const motion::WorldPose world = motion::forward_kinematics(s, motion::decode(one));
    for (const auto& [name, joint, child] : chain) {
      std::size_t b = 0;
      while (b < map.bones.size() && map.bones[b].second != name) ++b;
      ASSERT_LT(b, map.bones.size()) << name;
      Eigen::Quaterniond r = out[b].rotation;
      for (int p = parent[b]; p >= 0; p = parent[static_cast<std::size_t>(p)]) r = out[static_cast<std::size_t>(p)].rotation * r;
      const Eigen::Vector3d target = mirror(BoneFrames::tpose_direction(name));
      const Eigen::Vector3d bone =
          mirror((world.position(0, s.find(child)) - world.position(0, s.find(joint))).normalized());
      EXPECT_LE((r * target - bone).norm(), 1e-9) << name << " in training frame " << row;
      largest_turn = std::max(largest_turn, 1 - target.dot(bone));
      EXPECT_NEAR(out[b].rotation.norm(), 1, 1e-12);
      EXPECT_GE(out[b].rotation.w(), 0);
    }
  }
  EXPECT_GT(largest_turn, 0.1);  // the poses do move the bones away from the T-pose: the check can fail
  // The conventions themselves, which the check above holds for any choice of them: the skeleton faces +Z with its
  // right arm at -X (BVH), and a Unity humanoid facing +Z has its right arm at +X, the left at -X, the spine up.
  const motion::WorldPose rest = motion::forward_kinematics(s, motion::decode(m.base));
  EXPECT_LT(rest.position(0, s.find("RightArm")).x(), rest.position(0, s.find("Spine3")).x());
  EXPECT_GT(rest.position(0, s.find("LeftArm")).x(), rest.position(0, s.find("Spine3")).x());
  EXPECT_TRUE(mirror(BoneFrames::tpose_direction("RightUpperArm")).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(mirror(BoneFrames::tpose_direction("LeftUpperArm")).isApprox(-Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(mirror(BoneFrames::tpose_direction("Chest")).isApprox(Eigen::Vector3d::UnitY()));
  // And the right arm is sent on the right: its T-pose offset from the shoulder points along Unity's +X.
  std::size_t right = 0;
  while (map.bones[right].second != "RightUpperArm") ++right;
  EXPECT_GT(out[right].position.x(), 0.05);
  // The first mapped bone carries the root's position (metres), the others their T-pose offsets.
  EXPECT_NEAR(out[0].position.y(), m.base.channels(0, 1) * 0.01, 1e-9);
}

TEST(StreamBoneFrames, SkeletonSpaceIsTheLocalRotations) {
  const CoverbalModel& m = demo();
  const BoneFrames frames(m, coverbal::stream::bone_map("skeleton", m), BoneSpace::kSkeleton, 1.0);
  ASSERT_EQ(frames.bones(), m.pose_joints.size());
  const Eigen::VectorXd pose = m.training_poses.row(123).transpose();
  std::vector<BonePose> out;
  frames.convert(pose.data(), out);
  const motion::LocalPose local = motion::decode(coverbal::model::motion_from_poses(m, pose.transpose(), m.fps));
  for (std::size_t b = 0; b < out.size(); ++b) {
    const int j = m.base.skeleton.find(m.pose_joints[b]);
    EXPECT_EQ(*out[b].name, m.pose_joints[b]);
    EXPECT_LE(out[b].rotation.angularDistance(local.rotation(0, j)), 1e-6) << m.pose_joints[b];
    EXPECT_LE((out[b].position - local.translation(0, j)).norm(), 1e-9) << m.pose_joints[b];
  }
}

TEST(StreamBoneFrames, TheVmcMapNamesTheSpineByOrder) {
  // The demo model's Spine, Spine2, Spine3 and Mixamo's Spine, Spine1, Spine2 are both Spine, Chest, UpperChest.
  const auto names = [](const coverbal::stream::BoneMap& map) {
    std::vector<std::pair<std::string, std::string>> spine;
    for (const auto& b : map.bones)
      if (b.first.rfind("Spine", 0) == 0) spine.push_back(b);
    return spine;
  };
  using Pairs = std::vector<std::pair<std::string, std::string>>;
  EXPECT_EQ(names(coverbal::stream::bone_map("vmc", demo())),
            (Pairs{{"Spine", "Spine"}, {"Spine2", "Chest"}, {"Spine3", "UpperChest"}}));
  CoverbalModel mixamo = demo();
  for (auto& j : mixamo.base.skeleton.joints) {
    if (j.name == "Spine2") j.name = "Spine1";
    else if (j.name == "Spine3") j.name = "Spine2";
  }
  EXPECT_EQ(names(coverbal::stream::bone_map("vmc", mixamo)),
            (Pairs{{"Spine", "Spine"}, {"Spine1", "Chest"}, {"Spine2", "UpperChest"}}));
}

TEST(StreamBoneFrames, BoneMapsParseAndRefuseBadOnes) {
  const auto map = coverbal::stream::parse_bone_map("# a comment\nRightArm R_UpperArm\n\nLeftArm=L_UpperArm  # too\n", "m.txt");
  ASSERT_EQ(map.bones.size(), 2U);
  EXPECT_EQ(map.bones[1].first, "LeftArm");
  EXPECT_EQ(map.bones[1].second, "L_UpperArm");
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const coverbal::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([] { coverbal::stream::parse_bone_map("RightArm\n", "m.txt"); }).find("m.txt: line 1"), std::string::npos);
  EXPECT_NE(message([] { coverbal::stream::parse_bone_map("a b c\n", "m.txt"); }).find("line 1"), std::string::npos);
  EXPECT_NE(message([] { coverbal::stream::parse_bone_map("# nothing\n", "m.txt"); }).find("no bones"), std::string::npos);
  EXPECT_NE(message([] {
              BoneFrames(demo(), coverbal::stream::parse_bone_map("Tail T\n", "m.txt"), BoneSpace::kSkeleton, 1, "m.txt");
            }).find("no joint 'Tail'"),
            std::string::npos);
  EXPECT_NE(message([] {
              BoneFrames(demo(), coverbal::stream::parse_bone_map("RightArm A\nLeftArm A\n", "m.txt"), BoneSpace::kSkeleton,
                         1, "m.txt");
            }).find("two joints are sent as 'A'"),
            std::string::npos);
  EXPECT_NE(message([] { coverbal::stream::bone_map("/nonexistent/map.txt", demo()); }).find("/nonexistent/map.txt"),
            std::string::npos);
}

}  // namespace
