#pragma once
// Retargeting by name: a clip made for another skeleton (a motion-capture walk, a character
// library's clip, a Rigify rig's action) onto a rig's named joints.
//
// Computes, per frame (docs/rig.md, "Retargeting"):
//  1. Names. Each source joint maps to the rig joint it pivots about (Mixamo's LeftForeArm turns
//     the forearm about the elbow: elbow.L). The map is --map's, else the built-in one that
//     matches most joints: Mixamo ("mixamorig:" or any "prefix:" dropped), CMU's BVH names
//     (LHipJoint, LowerBack, ...), Rigify's bones (named for their segment, pivoting at their
//     head; DEF-/ORG- dropped) after the human metarig or the wolf's, or the rig's own joint
//     names (on a tie, the human metarig's names before the wolf's). Source joints that map to
//     nothing (fingers, eyes, an extra root, end sites) are skipped; their motion still reaches the
//     joints below them, because rotations are carried in world axes.
//  2. Frames. The rotation A that best aligns the mapped joints' rest positions (Kabsch, about
//     their centroids; scale does not matter) takes the source's world axes to the rig's.
//  3. Bones. A rig bone b whose head joint J maps to source joint s turns, in world axes, by
//     W_b = A G_s A^T Q_b: G_s the source joint's world rotation from its rest, Q_b the smallest
//     rotation from b's rest direction to the source's bone direction (s to the source joint of
//     b's tail, or of its nearest mapped joint below), so differing rest poses (a T-pose clip on
//     an A-pose scan) are aligned per bone - chain bones only: a bone out of a fork (pelvis to
//     hip, chest to clavicle) links joints the two skeletons place differently by construction,
//     and turning it would move every joint below; so does the shoulder girdle's bone (a
//     humanoid's clavicle to its shoulder), which a skeleton found in the shape runs through the
//     trunk and an artist's from the sternum in front. A bone whose head maps to nothing keeps its
//     parent's turn. The pose format's local rotations are then q_b = W_parent^-1 W_b.
//  4. Root motion: the source's topmost joint's displacement from the first frame, through A,
//     scaled by the ratio of hip heights (the pelvis above the lowest point, along the rig's up;
//     a BVH's unit is unknown, so only the ratio is used).
//
// Complexity: O(frames x (source joints + rig joints)). Deviations: no foot locking or IK
// clean-up; twist about a bone is carried as the source has it.
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "voxrig/pose/animation.hpp"

namespace voxrig {

/// A clip as its file describes it, whatever its skeleton (interchange/bvh.hpp reads BVH).
struct SourceClip {
  std::string source;  // the file, for errors
  double fps = 30;
  std::vector<std::string> names;
  std::vector<int> parents;                   // -1 at the root
  std::vector<Vec3> rest;                     // world (voxrig axes, +z up), the file's unit
  std::vector<std::optional<Vec3>> end_sites; // a joint's end site, where it has one
  std::vector<std::vector<Eigen::Quaterniond>> global;  // [frame][joint]: world rotation from rest
  std::vector<Vec3> root;                     // [frame]: the topmost joint's world position
  int frames() const { return int(global.size()); }
};

/// Source joint -> rig joint, as a --map file holds it ({"mixamorig:LeftArm": "shoulder.L"}).
using JointMap = std::map<std::string, std::string>;
JointMap read_joint_map(const std::filesystem::path& path);

/// The built-in maps by name: "mixamo", "cmu", "rigify" (the human metarig), "rigify_quadruped" (the wolf).
const std::map<std::string, JointMap>& builtin_joint_maps();

struct RetargetOptions {
  std::optional<JointMap> map;  // the user's; else the best built-in
};

struct Retargeted {
  Rig rig;
  Clip clip;
  std::string map;  // "--map", "mixamo", "cmu", "rigify", "rigify_quadruped" or "rig"
  std::vector<std::pair<std::string, std::string>> mapped; // source joint -> rig joint
  std::vector<std::string> skipped;                        // source joints that map to nothing
  double root_scale = 1;                                   // rig hip height / source hip height
};

/// Retargets `src` onto the rig `rest` carries (its armature, names and all). Throws InvalidData
/// when no source joint matches (naming the clip's joints and the maps tried) or when --map
/// names a joint the rig lacks.
Retargeted retarget(const SourceClip& src, const SkeletonTree& rest, const RetargetOptions& opt = {});

}  // namespace voxrig
