#pragma once
// The armature and its animation in glTF 2.0 binary (.glb) or JSON (.gltf) through tinygltf, with
// the axes, units, structure and import rules of interchange/bvh.hpp (glTF: Y up, metres); and a
// fly-through path as a glTF camera.
#include <filesystem>

#include "voxrig/interchange/retarget.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/pose/animation.hpp"

namespace voxrig {

void write_gltf(const std::filesystem::path& path, const Rig& rig, const Clip& clip);

/// @param fps  frame rate for glTF sampling (glTF stores times, not frames); 0 = from the file's
///             key times (their smallest spacing), or 24
ImportedClip read_gltf(const std::filesystem::path& path, const SkeletonTree& rest, double fps = 0);

/// Any glTF skin's animation as a source clip for retargeting (interchange/retarget.hpp), as
/// read_bvh_clip reads a BVH: the skin's joints (parents first), their bind-pose positions and
/// per-frame world rotations from the bind pose, in voxrig's axes.
SourceClip read_gltf_clip(const std::filesystem::path& path, double fps = 0);

/// Camera flight (.glb): a glTF 2.0 perspective camera with one translation and rotation key per
/// path sample, and the path as a line strip (glTF axes: Y up, metres, as write_gltf).
/// @param fov_deg  vertical field of view; @param aspect  width / height
void write_camera_gltf(const std::filesystem::path& path, const Centerline& line, double fov_deg, double aspect,
                       double fps);

}  // namespace voxrig
