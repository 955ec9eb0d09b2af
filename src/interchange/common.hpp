#pragma once
// Shared by the BVH and glTF backends: the axis change and where a bone's joint sits.
#include <Eigen/Core>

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

}  // namespace voxrig::interchange
