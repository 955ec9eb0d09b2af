#pragma once
// Shared by the BVH and glTF backends: the axis change and where a bone's joint sits.
#include <map>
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

/// The name each bone of a rig goes by in BVH: a template rig's bones after Rigify's convention,
/// named for the segment they span ("forearm.L" from the elbow to the wrist, "root" for the
/// whole body); any other bone by its tail joint, as the armature names it.
/// With mixamo, a humanoid template rig's bones are named after the Mixamo joint at their head
/// ("mixamorig:LeftForeArm" for the bone from the elbow to the wrist, "mixamorig:Hips" for the
/// root); the bones Mixamo's skeleton lacks (the pelvis to a hip, the chest to a clavicle, the
/// pelvis to the spine) get "mixamorig:" names of their own (LeftHipRoot, LeftShoulderRoot,
/// HipsSpine). InvalidArgument for mixamo on a rig that is no humanoid template rig.
std::vector<std::string> bone_names(const Armature& arm, BoneNaming naming = BoneNaming::rigify);

}  // namespace voxrig::interchange
