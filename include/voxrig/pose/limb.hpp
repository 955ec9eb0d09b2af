#pragma once
// Limbs of a skeleton tree and their rigid rotation (method §5, [gagvani1998] §4).
//
// A limb is named by a joint node J and one of its tree neighbours K: the nodes reached from K
// once the edge (J, K) is removed. Rotating it by R about J moves each of its nodes to
// p' = J + R (p - J). Rotations act in physical space (mm), so they stay rigid on anisotropic
// grids; positions are stored in index space. O(limb size).
#include <vector>

#include <Eigen/Geometry>

#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// Nodes of the limb (J, K), K first, in breadth-first order. Throws InvalidArgument when J or
/// K is not a node or K is not a tree neighbour of J.
std::vector<int> limb_nodes(const SkeletonTree& tree, int joint, int child);

/// Rotates the limb (J, K) by R (a rotation in world axes) about J's current position.
void rotate_limb(SkeletonTree& tree, int joint, int child, const Eigen::Matrix3d& rotation);

struct LimbChoice {
  int joint = -1;
  int child = -1;
};

/// The limb that holds the node nearest `tip` (a foot) and hinges at the node nearest `hinge`
/// (a hip) on the tree path from the tip towards the root. Index-space points.
/// Throws InvalidData when the tip's node is the joint itself or the tree has one node.
LimbChoice find_limb(const SkeletonTree& tree, const Vec3& hinge, const Vec3& tip);

/// Index of the node whose current position is nearest to p (index space).
int nearest_node(const SkeletonTree& tree, const Vec3& p);

}  // namespace voxrig
