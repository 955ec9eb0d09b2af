#pragma once
// An editing session: one object, its skeleton at the parameters the animator chooses, a pose
// and keyframes built on it, undo and redo, and the files and exports it writes. What
// `voxrig edit` serves over HTTP (edit/server.hpp); any other front end may drive it directly.
//
// Computes: for a volume input, its object and distance transform once (pipeline/skeletonize.hpp,
// ObjectField), then at each change of thinness, alpha or lossless mode the skeleton, its exact
// skeleton tree and the regrowth quality (skeletal voxels, missing, extra, Dice against the
// object), and with `rig` on, the rig of that tree (rig/rig.hpp: the significance and bone
// budget are parameters too, bridged through the object), which `voxrig edit` opens on; for a
// tree input, the tree as it is (its rig, if it carries one). The pose is kept as a voxrig pose document
// (docs/pose-format.md), edited by operations (limb rotations, radius edits, translation) and
// applied with apply_pose(); the posed tree is regrown with reconstruct(), the same calls
// `voxrig pose` and `voxrig reconstruct` make, so the counts agree voxel for voxel. Keyframes are
// poses at times; the animation they make is a voxrig animation document, baked with bake().
// Surfaces for display come from mask_surface() (edit/mesh.hpp).
//
// State and undo: every change is one step on the undo stack (a snapshot of the parameters, the
// pose and the keys); redo is cleared by a new change. Changes that carry the same `merge` key
// one after another (a slider moving, a drag) are one step. A change of skeleton parameters
// starts a new pose (node ids belong to one tree); undo brings the old tree and pose back.
//
// Threads: every public call locks the session, so calls from several threads are serialised and
// each sees a consistent state. Exports run as jobs on their own thread with a copy of what they
// need, reporting progress, while the session goes on.
//
// Files: the session reads only its input, and writes only inside its output folder; names are
// relative, without "..", and are refused (InvalidArgument) otherwise. Writes are atomic.
//
// Complexity: a parameter change costs the thinness test (O(N)), the tree (O(S log^2 S)) and one
// regrowth (O(sum of ball volumes)); an edit costs apply_pose() and a regrowth; a mesh is
// O(surface). Deviations: none from the library calls it makes.
#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "voxrig/edit/mesh.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig {

struct EditOptions {
  SkeletonOptions skeleton;          // the first skeleton's parameters (volume input)
  TreeOptions tree;                  // alpha (and cull distance) of the first tree
  PoseOptions pose;                  // bend tolerance, blended joints
  MeshOptions mesh;
  std::filesystem::path out_dir = ".";  // where saves and exports go (must exist)
  bool rig = false;                  // start on the rig (rig/rig.hpp) instead of the plain tree
  RigOptions rig_options;            // its first significance and bone budget
};

/// What the session holds at one step of its history.
struct EditSnapshot {
  /// The skeleton's options as resolved on the session's metric (checked once, where a change
  /// enters), and the tree's alpha and culling.
  ResolvedSkeleton skeleton{Metric{}, 2.0, false, DistanceMethod::two_pass};
  TreeOptions tree;
  bool rig = false;           // the tree is the rig of the skeleton tree (bridged, few joints)
  double significance = 1.0;  // the rig's pruning threshold
  int bones = 48;             // the rig's bone budget
  nlohmann::json pose;  // a voxrig pose document
  std::vector<std::pair<double, nlohmann::json>> keys;  // time (s) -> pose document, sorted
  double fps = 24;
};

class EditSession {
 public:
  /// Reads IN (a volume as `in` says, or a tree file: in.path) and makes the first skeleton.
  /// Throws the library's errors (IoError, InvalidData, InvalidArgument) for an input it cannot
  /// use. A front end makes `in` with source_for() (pipeline/skeletonize.hpp).
  EditSession(const VolumeSource& in, const EditOptions& opt, Progress& progress = null_progress());
  ~EditSession();
  EditSession(const EditSession&) = delete;
  EditSession& operator=(const EditSession&) = delete;

  /// The whole state as JSON: input, kind, geometry, parameters, counts, pose, keys, history
  /// depths and a version that grows with every change.
  nlohmann::json state() const;
  /// The current tree: rest or posed (or at `time` seconds of the keyframed animation), as flat
  /// arrays: world positions (mm), radii (the metric's unit and mm), parents, joints.
  nlohmann::json tree(const std::string& which = "posed", std::optional<double> time = std::nullopt) const;
  /// New skeleton parameters {thinness, alpha, lossless, rig, significance, bones, merge};
  /// returns state().
  nlohmann::json set_skeleton(const nlohmann::json& params);
  /// One pose operation (see docs/edit-api.md): rotate, scale_radius, translate, set_pose,
  /// clear_pose. Returns state() with the posed regrowth's count.
  nlohmann::json edit(const nlohmann::json& op);
  /// Keyframe operations: set, delete, goto, clear, fps. Returns state().
  nlohmann::json keys(const nlohmann::json& op);
  nlohmann::json undo();
  nlohmann::json redo();
  /// The "VXM1" surface of: "object" (the input's object, or the rest regrowth of a tree
  /// input), "rest" (the rest tree regrown), "posed", or "frame" at `time`.
  std::string mesh(const std::string& which, std::optional<double> time = std::nullopt);
  /// Writes the pose or the animation document to OUT/file (.json). Returns {path, bytes}.
  nlohmann::json save(const nlohmann::json& req);
  /// Reads a pose or animation document that a save wrote (OUT/file) back in (one undo step).
  /// An animation file ending in .bvh is a clip: written for this rig, or for another skeleton
  /// and retargeted by its joints' names (Mixamo, CMU, Rigify); one key a frame, and the state
  /// gains "retarget" (map, mapped, skipped).
  nlohmann::json load(const nlohmann::json& req);

 private:
  nlohmann::json load_clip_keys(const std::filesystem::path& path);

 public:
  /// Starts an export job {format: bvh|glb|vdb|nrrd|nii|mp4|gif, file}; returns {job}.
  nlohmann::json start_export(const nlohmann::json& req);
  /// A job's state {job, format, output, state: running|done|failed, stage, fraction, error}.
  nlohmann::json job(int id) const;

  /// Resolves a relative name inside the output folder; InvalidArgument for anything else.
  std::filesystem::path output_path(const std::string& name) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace voxrig
