// SPDX-License-Identifier: GPL-3.0-or-later
// Poses as named bones, for what a live session drives: VMC receivers (VTuber tools, Unity's EVMC4U, Unreal's
// VRM4U), plain OSC and JSON lines (cli/cmd_stream.cpp).
//
// A bone map names the skeleton's joints for the receiver, one "JOINT NAME" (or "JOINT=NAME") per line, '#' starts a
// comment; only mapped joints are sent, in the map's order. Presets (bone_map_presets()):
//   skeleton  every joint the pose vector covers, under its own name
//   vmc       the Mixamo-style names of the training skeleton as Unity's humanoid bones: Hips, the spine joints there
//             are (Spine, Spine1, Spine2, Spine3, in order) as Spine, Chest, UpperChest, then RightShoulder, RightArm,
//             RightForeArm, RightHand as RightShoulder, RightUpperArm, RightLowerArm, RightHand (and Left..., Neck,
//             Head); joints the skeleton lacks are left out
// Two spaces:
//   skeleton  each bone's local transform as the skeleton has it: rotation relative to its rest (all channels zero),
//             translation its offset (the root: its position), BVH's right-handed Y-up frame. What JSON lines and
//             plain OSC carry by default.
//   humanoid  what VMC receivers apply to a humanoid whose bones all have identity rest rotations in a T-pose (VRM's
//             normalized bones; Unity's humanoid): the skeleton is first posed in a T-pose (each mapped bone swung,
//             from its rest direction, to point up for the spine, neck and head, along +X for the left side and -X
//             for the right, the character facing +Z), with T_j that bone's world rotation there; then per frame
//               R_j = W_j T_j^-1        (W_j: the bone's world rotation in the frame)
//               rotation_j = R_p^-1 R_j  (p: its nearest mapped ancestor; none: identity)
//             so R_j turns the T-pose bone onto the frame's: R_j (target direction) = the frame's bone direction. The
//             translation is the T-pose offset from p (the first mapped bone: its position). Then mirrored into
//             Unity's left-handed frame: p -> (-px, py, pz), q = (x, y, z, w) -> (x, -y, -z, w).
// The direction of a bone is the one towards the descendant (skipping zero offsets) that best points where the
// T-pose sends it; a bone's side comes from its sent name (Left..., Right...), so the humanoid space needs Unity's
// names (the vmc preset, or a map to them). Positions are in metres (skeleton units times `metres_per_unit`).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "model/coverbal_model.h"
#include "motion/kinematics.h"

namespace coverbal::stream {

struct BoneMap {
  std::vector<std::pair<std::string, std::string>> bones;  // (skeleton joint, name sent)
};

// Parses the text form above. InputError naming `source` and the line for a line without two names.
BoneMap parse_bone_map(const std::string& text, const std::string& source);
// A preset's map for this model, or a file's (a name that is not a preset is read as a file).
BoneMap bone_map(const std::string& preset_or_file, const model::CoverbalModel& model);
const std::vector<std::string>& bone_map_presets();  // "skeleton", "vmc"

enum class BoneSpace { kSkeleton, kHumanoid };

struct BonePose {
  const std::string* name = nullptr;  // the map's name (valid while the BoneFrames lives)
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit, w >= 0
};

class BoneFrames {
 public:
  // InputError naming `source` for a mapped joint the skeleton lacks, or two joints sent under one name.
  BoneFrames(const model::CoverbalModel& model, BoneMap map, BoneSpace space, double metres_per_unit = 0.01,
             const std::string& source = "bone map");
  // The T-pose direction of a bone sent as `name` (humanoid space): +X for Left..., -X for Right..., else +Y.
  static Eigen::Vector3d tpose_direction(const std::string& name);
  // One pose vector [D] (model.layout()) -> out[b] for every mapped bone (out resized to bones()).
  void convert(const double* pose, std::vector<BonePose>& out) const;
  std::size_t bones() const { return map_.bones.size(); }
  const BoneMap& map() const { return map_; }

 private:
  const model::CoverbalModel& model_;
  BoneMap map_;
  std::vector<int> joints_;        // skeleton index of each mapped bone
  std::vector<int> mapped_parent_; // index into joints_ of the nearest mapped ancestor, -1 for none
  BoneSpace space_;
  double scale_;
  motion::LocalPose base_;
  motion::PoseLayout layout_;
  // Humanoid space: each mapped bone's T-pose world rotation (inverted) and T-pose offset from its mapped parent.
  std::vector<Eigen::Quaterniond> t_inverse_;
  std::vector<Eigen::Vector3d> t_offset_;
};

}  // namespace coverbal::stream
