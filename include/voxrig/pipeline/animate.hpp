#pragma once
// `voxrig animate`: a rig driven by an animation (voxrig JSON, BVH or glTF) regrown frame by
// frame into a volume sequence, optionally rendered to a video. The one path from an animation to
// pictures and video: the CLI, the editor's exports and the Python module's frames all pose,
// regrow and draw a frame with regrow_frame() and frame_picture(), and encode with
// animate_to_files() or animate_to_video().
// Complexity: per frame, the pose (O(nodes)), the regrowth (O(sum of ball volumes)) and, for a
// video, one picture (O(pixels x ray steps)); frames are regrown one at a time, so memory is one
// frame's volume plus the video's pictures.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "voxrig/core/progress.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/interchange/retarget.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/slice.hpp"

namespace voxrig {

/// Reads an animation by extension: .json (voxrig-animation), .bvh, .glb/.gltf.
/// @param fps  glTF sampling rate (0 = from the file)
ImportedClip load_clip(const std::filesystem::path& anim, const SkeletonTree& rest,
                       double tolerance = 2.0, double fps = 0);

/// How a clip found its rig: exactly (a file written for this armature) or retargeted by name.
struct ClipSource {
  bool retargeted = false;
  std::string map;                                          // the name map used
  std::vector<std::pair<std::string, std::string>> mapped;  // source joint -> rig joint
  std::vector<std::string> skipped;                         // source joints mapped to nothing
  double root_scale = 1;
};

/// As load_clip, and a BVH made for another skeleton (its joints are not this tree's) is
/// retargeted by name onto the rig (interchange/retarget.hpp): with `map`, through it. Throws
/// InvalidData naming the clip's joints and the maps tried when nothing matches.
ImportedClip load_clip(const std::filesystem::path& anim, const SkeletonTree& rest, double tolerance, double fps,
                       const std::optional<JointMap>& map, ClipSource* how);

struct AnimateOptions {
  std::string format = "vdb";      // vdb | nrrd | nii
  /// How a frame is posed: blended joints (skinning near joints, and the regrowth's edge fill
  /// along stretched edges), their blend length and the bend tolerance.
  PoseOptions pose;
  std::filesystem::path video;     // optional .mp4/.gif of the frames
  /// The video's pictures, as `voxrig render` draws them: mode, window, view, size. The camera
  /// is fixed for the whole video: with fit = object it frames every frame's posed object (the
  /// union of their balls), with fit = grid the grid. Grey frames (`values`) are drawn from their
  /// grey values (the CLI's default mode for them is dvr), with the window fixed to the rest
  /// volume's value range unless one is given.
  RenderOptions render;
  /// Instead of ray casting: one slice of each frame (render/slice.hpp), or `montage` slices of it.
  std::optional<SliceOptions> slice;
  int montage = 0;
  /// Grey values: frames keep the rest volume's values (its voxel type) by this mapping; unset
  /// writes 0/1 masks. `rest` must then point to the rest volume, on the tree's grid.
  std::optional<ValueMapping> values;
  const AnyGrid* rest = nullptr;
  double background = 0;           // grey frames: the value outside the object
  bool labels = false;             // grey frames of a label map: labels carried, never blended
  void validate() const;
};

struct AnimateResult {
  int frames = 0;
  Timings timings;
};

/// A volume sequence written all or nothing: stages DIR/frame_0001<ext> ... by calling
/// `write(f, path)` for f = 0 .. frames-1, then `before_commit()` (may be empty), then replaces
/// the older frames of that extension in DIR and moves the new ones in. A throw anywhere leaves
/// DIR as it was (and removes it if this call created it).
void write_frame_files(const std::filesystem::path& dir, const std::string& ext, int frames,
                       const std::function<void(int, const std::filesystem::path&)>& write,
                       const std::function<void()>& before_commit, Progress& progress);
/// The file extension of a frame format: ".vdb", ".nrrd" or ".nii.gz".
std::string frame_extension(const std::string& format);

/// One frame regrown: what a frame file holds (grey values in the rest volume's type, or the
/// 0/1 mask) and, for grey frames when asked for, their object (the outline slices draw).
struct RegrownFrame {
  AnyGrid volume;
  Mask object;  // grey frames only; for mask frames the volume is the object
  /// The object: `object` for grey frames, the volume itself for mask frames.
  const Mask& mask() const;
};

/// Frame f posed (opt.pose) and regrown as a frame file holds it (stages "pose", then "values"
/// or "regrow" in `timings`). `with_object`: grey frames also return their object.
RegrownFrame regrow_frame(const Rig& rig, const Clip& clip, int f, const AnimateOptions& opt, bool with_object = false,
                          Progress& progress = null_progress(), Timings* timings = nullptr);

/// The camera every picture of an animation is drawn with: opt.render, framing with fit = object
/// the union of every frame's posed balls, and for grey frames a window from the background up to
/// the rest volume's largest value (unless one is given). Unchanged for slices and montages.
RenderOptions animation_camera(const Rig& rig, const Clip& clip, const AnimateOptions& opt);

/// A frame's picture as `voxrig animate --video` draws it: its slice or montage (opt.slice,
/// opt.montage) with the object's outline, or the ray-cast volume through `camera`.
Image frame_picture(const RegrownFrame& frame, const AnimateOptions& opt, const RenderOptions& camera,
                    Progress& progress = null_progress());

/// The video opt.video of the animation alone (no volume files): each frame regrown, drawn and
/// dropped in turn, then encoded (stages "pose", "regrow"/"values", "render", "video").
/// IoError before any work when ffmpeg is missing.
AnimateResult animate_to_video(const Rig& rig, const Clip& clip, const AnimateOptions& opt,
                               Progress& progress = null_progress());

/// Writes DIR/frame_0001.<ext> ... atomically (all frames or none; older frame files of the
/// same extension are replaced). VDB frames are float fog grids "density" (0..1, background 0)
/// with the grid's transform, which Blender's volume import plays as a sequence.
AnimateResult animate_to_files(const Rig& rig, const Clip& clip, const std::filesystem::path& dir,
                               const AnimateOptions& opt, Progress& progress = null_progress());

}  // namespace voxrig
