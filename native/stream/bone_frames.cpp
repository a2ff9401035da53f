// SPDX-License-Identifier: GPL-3.0-or-later
#include "stream/bone_frames.h"

#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/error.h"
#include "motion/pose_vector.h"

namespace coverbal::stream {
namespace {

// Mixamo-style joint names (the ZEGGS skeleton's) -> Unity HumanBodyBones, the names VMC's /VMC/Ext/Bone/Pos uses.
// The spine is mapped by order instead (kSpineJoints -> kSpineBones): Mixamo's Spine, Spine1, Spine2 and the demo
// model's Spine, Spine2, Spine3 are both Spine, Chest, UpperChest.
const char* const kSpineJoints[] = {"Spine", "Spine1", "Spine2", "Spine3"};
const char* const kSpineBones[] = {"Spine", "Chest", "UpperChest"};
const std::pair<const char*, const char*> kVmcNames[] = {
    {"Hips", "Hips"},
    {"Neck", "Neck"},
    {"Head", "Head"},
    {"RightShoulder", "RightShoulder"},
    {"RightArm", "RightUpperArm"},
    {"RightForeArm", "RightLowerArm"},
    {"RightHand", "RightHand"},
    {"LeftShoulder", "LeftShoulder"},
    {"LeftArm", "LeftUpperArm"},
    {"LeftForeArm", "LeftLowerArm"},
    {"LeftHand", "LeftHand"},
};

int joint_index(const motion::Skeleton& s, const std::string& name) {
  for (std::size_t j = 0; j < s.joints.size(); ++j)
    if (s.joints[j].name == name) return static_cast<int>(j);
  return -1;
}

}  // namespace

const std::vector<std::string>& bone_map_presets() {
  static const std::vector<std::string> presets{"skeleton", "vmc"};
  return presets;
}

BoneMap parse_bone_map(const std::string& text, const std::string& source) {
  BoneMap map;
  std::istringstream in(text);
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    for (char& c : line)
      if (c == '=' || c == '\t' || c == '\r') c = ' ';
    std::istringstream words(line);
    std::string joint, name, extra;
    if (!(words >> joint)) continue;
    if (!(words >> name) || (words >> extra))
      throw InputError(source, "line " + std::to_string(number) + ": expected 'JOINT NAME', got '" + line + "'");
    map.bones.emplace_back(joint, name);
  }
  if (map.bones.empty()) throw InputError(source, "the bone map names no bones");
  return map;
}

BoneMap bone_map(const std::string& preset_or_file, const model::CoverbalModel& model) {
  const motion::Skeleton& s = model.base.skeleton;
  BoneMap map;
  if (preset_or_file == "skeleton") {
    for (const std::string& j : model.pose_joints) map.bones.emplace_back(j, j);
    return map;
  }
  if (preset_or_file == "vmc") {
    std::set<std::string> sent;
    for (const auto& [joint, name] : kVmcNames) {
      if (joint_index(s, joint) >= 0 && sent.insert(name).second) map.bones.emplace_back(joint, name);
      if (std::string(joint) != "Hips") continue;
      std::size_t next = 0;  // right after the hips: the spine joints there are, in order, as far as Unity names go
      for (const char* spine : kSpineJoints)
        if (joint_index(s, spine) >= 0 && next < std::size(kSpineBones)) map.bones.emplace_back(spine, kSpineBones[next++]);
    }
    if (map.bones.empty())
      throw InputError("vmc bone map", "the model's skeleton has none of the Mixamo-style joint names the preset maps: "
                                       "give a bone map file");
    return map;
  }
  std::ifstream f(preset_or_file, std::ios::binary);
  if (!f) throw InputError(preset_or_file, "cannot read the bone map (presets: skeleton, vmc)");
  std::ostringstream text;
  text << f.rdbuf();
  return parse_bone_map(text.str(), preset_or_file);
}

Eigen::Vector3d BoneFrames::tpose_direction(const std::string& name) {
  if (name.rfind("Left", 0) == 0) return Eigen::Vector3d::UnitX();
  if (name.rfind("Right", 0) == 0) return -Eigen::Vector3d::UnitX();
  return Eigen::Vector3d::UnitY();
}

namespace {

// The rest direction of joint j's bone: towards the descendant with a non-zero offset (through zero-offset joints)
// that points most along `target`; `target` itself when the joint has no such descendant.
Eigen::Vector3d rest_direction(const motion::Skeleton& s, int j, const Eigen::Vector3d& target) {
  Eigen::Vector3d best = target;
  double best_dot = -2;
  std::vector<std::pair<int, Eigen::Vector3d>> todo;
  for (int c : s.children(j)) todo.emplace_back(c, Eigen::Vector3d::Zero());
  while (!todo.empty()) {
    const auto [c, above] = todo.back();
    todo.pop_back();
    const Eigen::Vector3d v = above + s.joints[static_cast<std::size_t>(c)].offset;
    if (v.norm() < 1e-9) {
      for (int g : s.children(c)) todo.emplace_back(g, v);
      continue;
    }
    const double dot = v.normalized().dot(target);
    if (dot > best_dot) {
      best_dot = dot;
      best = v.normalized();
    }
  }
  return best;
}

}  // namespace

BoneFrames::BoneFrames(const model::CoverbalModel& model, BoneMap map, BoneSpace space, double metres_per_unit,
                       const std::string& source)
    : model_(model), map_(std::move(map)), space_(space), scale_(metres_per_unit) {
  if (!(metres_per_unit > 0)) throw std::invalid_argument("bone frames: metres per unit must be > 0");
  const motion::Skeleton& s = model.base.skeleton;
  std::set<std::string> names;
  for (const auto& [joint, name] : map_.bones) {
    const int j = joint_index(s, joint);
    if (j < 0) throw InputError(source, "the model's skeleton has no joint '" + joint + "'");
    if (!names.insert(name).second) throw InputError(source, "two joints are sent as '" + name + "'");
    joints_.push_back(j);
  }
  for (std::size_t b = 0; b < joints_.size(); ++b) {
    int p = s.joints[static_cast<std::size_t>(joints_[b])].parent, found = -1;
    for (; p >= 0 && found < 0; p = s.joints[static_cast<std::size_t>(p)].parent)
      for (std::size_t a = 0; a < joints_.size(); ++a)
        if (joints_[a] == p) found = static_cast<int>(a);
    mapped_parent_.push_back(found);
  }
  base_ = motion::decode(model.base);
  layout_ = model.layout();
  // The T-pose: every skeleton joint's world rotation there (mapped bones swung onto their target direction, the
  // others keep their parent's), and the positions it gives.
  const std::size_t J = s.joints.size();
  std::vector<Eigen::Quaterniond> t_world(J, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Vector3d> t_position(J, Eigen::Vector3d::Zero());
  for (std::size_t j = 0; j < J; ++j) {
    const int parent = s.joints[j].parent;
    t_world[j] = parent >= 0 ? t_world[static_cast<std::size_t>(parent)] : Eigen::Quaterniond::Identity();
    t_position[j] = parent >= 0 ? Eigen::Vector3d(t_position[static_cast<std::size_t>(parent)] +
                                                  t_world[static_cast<std::size_t>(parent)] * s.joints[j].offset)
                                : Eigen::Vector3d(base_.translation(0, 0));
    for (std::size_t b = 0; b < joints_.size(); ++b) {
      if (joints_[b] != static_cast<int>(j)) continue;
      const Eigen::Vector3d target = tpose_direction(map_.bones[b].second);
      // Rest rotations are identity in the skeleton's zero pose, so the swing alone is the T-pose world rotation.
      t_world[j] = Eigen::Quaterniond::FromTwoVectors(rest_direction(s, static_cast<int>(j), target), target);
    }
  }
  for (std::size_t b = 0; b < joints_.size(); ++b) {
    const auto j = static_cast<std::size_t>(joints_[b]);
    t_inverse_.push_back(t_world[j].conjugate());
    const int p = mapped_parent_[b];
    t_offset_.push_back(p >= 0 ? Eigen::Vector3d(t_position[j] - t_position[static_cast<std::size_t>(joints_[static_cast<std::size_t>(p)])])
                               : t_position[j]);
  }
}

void BoneFrames::convert(const double* pose, std::vector<BonePose>& out) const {
  const Eigen::Index D = layout_.dimension();
  const motion::Motion::RowMatrix Y = Eigen::Map<const motion::Motion::RowMatrix>(pose, 1, D);
  const motion::LocalPose local = motion::from_pose_vectors(model_.base.skeleton, Y, layout_, base_);
  out.resize(joints_.size());
  if (space_ == BoneSpace::kSkeleton) {
    for (std::size_t b = 0; b < joints_.size(); ++b) {
      Eigen::Quaterniond q = local.rotation(0, joints_[b]).normalized();
      if (q.w() < 0) q.coeffs() = -q.coeffs();
      out[b].name = &map_.bones[b].second;
      out[b].position = local.translation(0, joints_[b]) * scale_;
      out[b].rotation = q;
    }
    return;
  }
  const motion::WorldPose world = motion::forward_kinematics(model_.base.skeleton, local);
  std::vector<Eigen::Quaterniond> r(joints_.size());
  for (std::size_t b = 0; b < joints_.size(); ++b) r[b] = (world.rotation(0, joints_[b]) * t_inverse_[b]).normalized();
  for (std::size_t b = 0; b < joints_.size(); ++b) {
    const int p = mapped_parent_[b];
    Eigen::Quaterniond q = p >= 0 ? Eigen::Quaterniond(r[static_cast<std::size_t>(p)].conjugate() * r[b]) : r[b];
    q.normalize();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    Eigen::Vector3d position = (p >= 0 ? t_offset_[b] : Eigen::Vector3d(world.position(0, joints_[b]))) * scale_;
    out[b].name = &map_.bones[b].second;
    out[b].position = Eigen::Vector3d(-position.x(), position.y(), position.z());
    out[b].rotation = Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
  }
}

}  // namespace coverbal::stream
