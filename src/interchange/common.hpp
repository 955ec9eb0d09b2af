#pragma once
// Shared by the BVH and glTF backends: the axis change and where a bone's joint sits.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "voxrig/interchange/bvh.hpp"
#include "voxrig/pose/animation.hpp"

namespace voxrig::interchange {

/// World (right-handed, +z up) to the Y-up convention of BVH and glTF: (x, y, z) -> (x, z, -y).
inline Eigen::Matrix3d axes() {
  Eigen::Matrix3d c;
  c << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return c;
}

/// World position (mm) of the joint that carries bone j: its head (the root: the root node).
inline Vec3 joint_head(const Rig& r, int j) {
  const Joint& jt = r.armature.joints[std::size_t(j)];
  return rest_world(r.tree, jt.parent < 0 ? jt.node : r.armature.joints[std::size_t(jt.parent)].node);
}

/// A humanoid template rig's bones under Rigify's names: tail joint -> the segment it ends
/// ("wrist.L" -> "forearm.L"). Export names bones by it, retargeting reads Rigify's names back.
const std::map<std::string, std::string>& rigify_segments();
/// The same for a quadruped template rig, after Rigify's wolf metarig ("wrist.L" -> "front_shin.L").
const std::map<std::string, std::string>& rigify_quadruped_segments();
/// The fingers of a template rig (--detail hands) by Mixamo's word for them: {"Thumb", "thumb"},
/// {"Index", "index"}, ... ("mixamorig:LeftHandIndex1" turns "index.L.1").
const std::vector<std::pair<std::string, std::string>>& mixamo_fingers();


/// The rest tree's own rig when a file names its joints as that rig does: by the armature's joint
/// names, or by its bones' Rigify names (bone_names), the file's joints in any order with the same
/// parents. `index[k]` is then the armature joint of the file's joint k. Empty for a tree without a
/// rig, or for other names (rig_for_joint_names then reads node-coded ones).
std::optional<Rig> rig_named_by(const SkeletonTree& rest, const std::vector<std::string>& names,
                                const std::vector<int>& parents, std::vector<int>& index);

}  // namespace voxrig::interchange
