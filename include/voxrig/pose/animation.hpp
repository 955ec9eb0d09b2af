#pragma once
// Keyframed animation of a skeleton tree, baked to frames, and the rig it drives.
//
// An animation file ("voxrig-animation", docs/pose-format.md) lists keyframes (time in seconds,
// a pose each, inline or a pose file) and a frame rate. Per bone, rotations are interpolated
// with quaternion slerp on the shortest arc: LINEAR, STEP (hold), or SMOOTH (slerp with an
// ease-in/ease-out parameter, t' = 3t^2 - 2t^3). Root translation and radius edits interpolate
// linearly. IK goals inside a keyframe are solved at that keyframe and interpolate like any
// rotation. Frames are i/fps for i = 0..round(duration*fps); the duration defaults to the last
// keyframe's time.
#include <filesystem>
#include <string>
#include <vector>

#include "voxrig/pose/armature.hpp"
#include "voxrig/pose/pose.hpp"

namespace voxrig {

enum class Interpolation { linear, step, smooth };

struct Keyframe {
  double time = 0;  // seconds, increasing
  Pose pose;
};

struct Animation {
  double fps = 24;
  double duration = -1;  // seconds; -1 = the last keyframe's time
  Interpolation interpolation = Interpolation::linear;
  std::vector<Keyframe> keys;
  std::vector<RadiusEdit> edits;  // for every frame (add_limb belongs here)
};

Animation parse_animation(const nlohmann::json& j, const std::string& source,
                          const std::filesystem::path& base_dir);
Animation read_animation(const std::filesystem::path& path);

/// The tree (with new limbs) and the armature an animation drives.
struct Rig {
  SkeletonTree tree;
  Armature armature;
  std::vector<Pose> poses;  // the keyframes' poses with their places resolved (bake uses them)
};

/// Per-frame local bone rotations (per armature joint), root translation (mm) and radii.
struct Clip {
  double fps = 24;
  Interpolation interpolation = Interpolation::linear;
  std::vector<std::vector<Eigen::Quaterniond>> local;  // [frame][joint]
  std::vector<Vec3> root;                              // [frame]
  std::vector<std::vector<double>> dt;                 // [frame][node]; empty = rest radii
  int frames() const { return int(local.size()); }
};

Rig make_rig(const SkeletonTree& rest, const Animation& anim, double tolerance = 2.0);
Clip bake(const Animation& anim, const Rig& rig);

/// The tree at frame f (positions and radii moved). InvalidArgument when f is outside the clip.
SkeletonTree frame_tree(const Rig& rig, const Clip& clip, int frame, const PoseOptions& opt = {});

/// The rig an exported file describes: joint names encode their tree nodes ("bend_12"), so the
/// armature is rebuilt exactly from them and checked against `rest` (names and parents, given
/// as indices into `names`, -1 for the root). Throws InvalidData "<source>: made for a
/// different armature: ..." when they do not fit this tree.
Rig rig_for_joint_names(const SkeletonTree& rest, const std::vector<std::string>& names,
                        const std::vector<int>& parents, const std::string& source);

/// A rig and a clip read from a file (interchange/bvh.hpp, interchange/gltf.hpp).
struct ImportedClip {
  Rig rig;
  Clip clip;
};

/// A rest clip of one frame, for exporting a bare armature.
Clip rest_clip(const Rig& rig);

}  // namespace voxrig
