#pragma once
// Poses: rotations of limbs about joints, radius edits (bulge, pinch, ripple), new limbs, and
// inverse kinematics (method §5, [gagvani1998] §4-5). docs/pose-format.md documents the file.
//
// A rotation names a joint (a joint name or any node id) and optionally a child (a tree
// neighbour's node id or a joint name below it): the limb from the joint through that child
// turns about the joint. Without a child every limb below the joint turns (at the root: the
// whole object). Rotations are local: a child limb turns in its parent's already-rotated frame,
// so nested limbs compose outward from the root. Axis-angle (degrees), quaternion [w,x,y,z] or
// Euler angles with an explicit order ("XYZ" = Rx * Ry * Rz, applied right to left) are accepted.
// Axes are world axes at rest (mm space, +z up for the renderer).
//
// Radius edits scale DT: bulge (factor > 1) and pinch (< 1) with a smooth fall-off
// w = (1 - (d/R)^2)^2 around a node; ripple multiplies by 1 + A sin(2 pi s / L + phase) along the
// tree path between two nodes (s = arc length, mm); add_limb pulls a new chain of nodes out of a
// node towards a point, interpolating position and radius.
//
// IK (FABRIK [aristidou2011]): moves an end joint towards a target over a chain of N bones,
// solved after the explicit rotations and turned into bone rotations (so keyframes interpolate
// it like any other rotation).
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json_fwd.hpp>

#include "voxrig/pose/armature.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// A joint or node reference as written in a file: a name, a node id, or a place ("at": world
/// mm, the nearest joint; resolve_places() turns it into a node id).
struct NodeRef {
  std::variant<std::string, int> ref;
  std::string where;  // "file: rotations[2].joint", for errors
  std::optional<Vec3> at;  // world mm
};

/// A limb given by a cutting plane: the part of the skeleton on the normal's side turns about
/// the place where the plane meets the skeleton (the tree edge crossing it nearest `point`).
struct PlaneLimb {
  Vec3 point = Vec3::Zero(), normal = Vec3::UnitZ();  // world mm; normal non-zero
};

/// A limb given by a label map: the nodes whose rest voxel holds label `label` in `labels` (a
/// volume on the tree's grid), jointed where they meet the rest of the tree.
struct LabelLimb {
  double label = 0;
  std::filesystem::path labels;
};

struct LimbRotation {
  NodeRef joint;
  std::optional<NodeRef> child;
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  std::optional<PlaneLimb> plane;  // instead of joint and child
  std::optional<LabelLimb> label;  // instead of joint and child
};

struct RadiusEdit {
  enum class Type { scale, bulge, pinch, ripple, add_limb };
  Type type = Type::scale;
  NodeRef node;                  // centre (scale/bulge/pinch), start (ripple, add_limb)
  std::optional<NodeRef> to;     // ripple: end of the path
  double factor = 1.0;           // scale/bulge/pinch
  double falloff = 0.0;          // mm; 0 = that node alone
  double amplitude = 0.0, wavelength = 10.0, phase = 0.0;  // ripple (phase in degrees)
  Vec3 target = Vec3::Zero();    // add_limb: tip, index space
  double tip_radius = -1;        // add_limb: chamfer units at the tip; -1 = half the start's
  double step = 1.0;             // add_limb: spacing of the new nodes, voxels
};

struct IkGoal {
  NodeRef end;
  int chain = 2;                 // bones moved, >= 1
  Vec3 target = Vec3::Zero();    // world (mm)
  int iterations = 32;
};

struct Pose {
  std::vector<LimbRotation> rotations;
  Vec3 root_translation = Vec3::Zero();  // mm
  std::vector<RadiusEdit> edits;
  std::vector<IkGoal> ik;
};

/// Parses a pose object; errors name `where` and the field (InvalidData). Relative label-map
/// paths are taken from `base_dir` (the pose file's folder).
Pose parse_pose(const nlohmann::json& j, const std::string& where, const std::filesystem::path& base_dir = {});

/// Reads a label map: the voxels of `labels` equal to `label`, as a mask on the file's grid.
/// InvalidData for a label the file does not hold. The pipeline library installs the reader
/// (the volume readers live above this floor); without one, label limbs are refused.
using LabelReader = std::function<Mask(const std::filesystem::path& labels, double label)>;
void set_label_reader(LabelReader reader);

/// Turns every place in a pose into node ids, once, before any rotation: "at" to the nearest
/// joint of `arm` (a point outside the object is an error naming the nearest object voxel), a
/// plane and a label to the joint node and the child node of the limb they cut out. Throws
/// InvalidData (naming the place in the file) for a plane that misses the skeleton, a label no
/// node lies in, or a limb that would hold the root.
void resolve_places(Pose& pose, const SkeletonTree& tree, const Armature& arm);
/// True when the pose names any joint or limb by a place.
bool has_places(const Pose& pose);
Pose read_pose(const std::filesystem::path& path);

/// A rotation from its JSON form (axis+angle, quaternion or euler+order); errors name
/// "source: where.field".
Eigen::Quaterniond parse_rotation(const nlohmann::json& j, const std::string& source, const std::string& where);

struct PoseOptions {
  double tolerance = 2.0;  // armature bend tolerance, mm
  bool blend = false;      // blend bone transforms near joints (no cracks, no pile-up)
  double blend_length = 1.0;  // blend zone, in radii of the joint's ball
};

/// Node ids a pose refers to by number as joints (they become armature joints).
std::vector<int> referenced_joint_nodes(const Pose& pose);

/// The node an edit names: an id, or a joint name (root, end_<id>, bend_<id>, branch_<id>,
/// root_<id>), which carries its node. Throws InvalidData for anything else.
int resolve_edit_node(const NodeRef& ref, const SkeletonTree& tree);
/// The node id a joint name carries ("end_84" -> 84); none for "root" or other names.
std::optional<int> joint_name_node(const std::string& name);
/// Applies add_limb edits to the rest tree (new nodes appended, parents first). A tip outside
/// the grid, a tip radius larger than the grid, or more nodes than the memory budget allows is
/// an InvalidData before any node is made.
SkeletonTree with_new_limbs(const SkeletonTree& rest, const std::vector<RadiusEdit>& edits);
/// DT after the radius edits other than add_limb, per node (rest positions).
std::vector<double> edited_radii(const SkeletonTree& tree, const std::vector<RadiusEdit>& edits);

/// Local rotations per joint of the armature for the pose's rotations and IK.
struct BonePose {
  std::vector<Eigen::Quaterniond> local;
  Vec3 root_translation = Vec3::Zero();
};
/// IK keeps to the joints' limits (a rig's): after FABRIK, each bone of the chain is clamped and
/// cyclic coordinate descent, clamped at every step, brings the end towards the target.
/// Explicit rotations are the animator's own and are not clamped.
BonePose resolve_pose(const Pose& pose, const SkeletonTree& tree, const Armature& arm);

/// A local bone rotation clamped to its limits: swing-twist about the bone's rest direction
/// `bone` (world), the twist clamped to its range and the swing to the cone.
Eigen::Quaterniond clamp_to_limits(const Eigen::Quaterniond& q, const Vec3& bone, const JointLimits& limits);

/// The world (mm) rigid map of every node for bone poses: rigid, or blended near joints.
std::vector<Eigen::Isometry3d> pose_transforms(const SkeletonTree& tree, const Armature& arm, const BonePose& bp,
                                               const PoseOptions& opt = {});
/// Moves every node by its map: position (index space) and rotation.
void apply_transforms(SkeletonTree& tree, const std::vector<Eigen::Isometry3d>& maps);

/// Node positions (index space) for bone poses: rigid, or blended near joints.
std::vector<Vec3> pose_positions(const SkeletonTree& tree, const Armature& arm, const BonePose& bp,
                                 const PoseOptions& opt = {});

/// Everything at once: the posed tree (positions and radii moved, new limbs added).
SkeletonTree apply_pose(const SkeletonTree& rest, const Pose& pose, const PoseOptions& opt = {});

/// Resolves a reference to a node id (names through the armature). Throws InvalidData.
int resolve_node(const NodeRef& r, const SkeletonTree& tree, const Armature* arm);

}  // namespace voxrig
