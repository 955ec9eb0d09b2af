#pragma once
// The armature: a small bone hierarchy over the skeleton tree, what an animator works with.
//
// Spurs go first: a leaf chain shorter than 1.5x the radius of the ball it leaves from is noise
// of the skeleton's surface, not a limb (its nodes ride with the bone they hang from). Then
// joints sit at the root, at branch nodes (degree >= 3 in the pruned tree), at end nodes
// (degree 1) and at bends: each chain between two such nodes is simplified with Douglas-Peucker
// (tolerance in mm) and the kept vertices become bend joints. Callers may force extra joints
// (any node ids) - a pose that rotates at node 178 makes node 178 a joint.
//
// Bones: every joint but the root is the tail of exactly one bone, whose head is its parent
// joint; the bone carries the name of its tail joint. Rotating bone "end_40" rotates the chain
// from its head to node 40 and everything beyond, about the head (method §5 limb (J, K) with J the
// head and K the first node of the chain). Every tree node is bound to one bone: the nodes after
// the head up to and including the tail belong to the bone; the root node belongs to "root".
//
// A tree that carries a rig (voxrig rig) has its armature saved: its joints are the rig's, with
// the rig's names and limits, and the tolerance and prune options do not apply.
//
// Names are stable for a given tree: "root", then "branch_<id>" (two or more bones below),
// "end_<id>" (none) or "bend_<id>" (one), with the node id, so an exported rig names the nodes it
// needs to be rebuilt exactly. O(n x pruning rounds) to build.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

enum class JointKind { root, branch, end, bend, forced };

struct Joint {
  std::string name;
  JointKind kind;
  int node = -1;    // tree node id
  int parent = -1;  // parent joint index, -1 for the root
  int degree = 0;   // tree degree of the node
  int edge_child = -1;  // first tree node after the head on the way to this joint (-1 at root)
  JointLimits limits;   // from a rig; free (180 degrees, +-180) otherwise
};

struct ArmatureOptions {
  double tolerance = 2.0;        // mm: Douglas-Peucker tolerance for bend joints (> 0)
  std::vector<int> extra_joints; // node ids forced to be joints (named "bend_<id>")
  std::vector<int> joint_nodes;  // with exact: the bend joints, as read from an exported rig
  bool exact = false;            // joints are the roots and the listed nodes only (import)
  double prune = 1.5;            // a leaf chain shorter than prune x the radius of the ball it
                                 // starts from is a spur, not a limb (0 = keep every branch)
  void validate() const;
};

struct Armature {
  std::vector<Joint> joints;    // parents before children; joints[0] is the root
  std::vector<int> node_bone;   // per tree node: the joint index of the bone it is bound to

  /// Joint index by name, or by a node id written as a number ("17" or 17 in JSON); -1 if none.
  int find(const std::string& name) const;
  int joint_of_node(int node) const;  // -1 when the node is no joint
  std::vector<std::vector<int>> child_joints() const;
};

/// The armature of a tree. A tree that carries a rig (rig/rig.hpp) gives the rig's joints, names,
/// kinds and limits (plus opt.extra_joints); any other tree gets the joints described above.
Armature build_armature(const SkeletonTree& tree, const ArmatureOptions& opt = {});

std::string_view to_string(JointKind k);

/// The joints as JSON, the form `voxrig joints --json` prints and the Python module returns: per
/// joint its name, kind, node, position (index space), world (mm), radius (the metric's unit),
/// radius_mm, degree, parent joint name (null at the root) and limits ({"cone": degrees,
/// "twist": [min, max]}; free for a tree without a rig).
nlohmann::json joints_json(const SkeletonTree& tree, const Armature& arm);

/// Rigid transforms of the bones (world space, mm): per joint index, the transform of the nodes
/// bound to that bone.
using BoneTransforms = std::vector<Eigen::Isometry3d>;

/// Forward kinematics: local rotations per joint (the bone's rotation about its head, in its
/// parent's rotated frame; at the root, a rotation about the root node) and the root's
/// translation (mm). `local` may be shorter than the joint list (identity for the rest).
BoneTransforms forward_kinematics(const SkeletonTree& rest, const Armature& arm,
                                  const std::vector<Eigen::Quaterniond>& local,
                                  const Vec3& root_translation = Vec3::Zero());

/// Recovers local rotations and the root translation from bone transforms (inverse of FK).
void local_from_transforms(const SkeletonTree& rest, const Armature& arm, const BoneTransforms& T,
                           std::vector<Eigen::Quaterniond>& local, Vec3& root_translation);

/// World position (mm) of a tree node in the tree as given (its `position`; the rest pose for a
/// rest tree).
Vec3 rest_world(const SkeletonTree& tree, int node);

}  // namespace voxrig
