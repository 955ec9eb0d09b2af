#pragma once
// `voxrig animate`: a rig driven by an animation (voxrig JSON, BVH or glTF) regrown frame by
// frame into a volume sequence, optionally rendered to a video.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "voxrig/core/progress.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/interchange/interchange.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/slice.hpp"

namespace voxrig {

/// Reads an animation by extension: .json (voxrig-animation), .bvh, .glb/.gltf.
/// @param fps  glTF sampling rate (0 = from the file)
ImportedClip load_clip(const std::filesystem::path& anim, const SkeletonTree& rest,
                       double tolerance = 2.0, double fps = 0);

struct AnimateOptions {
  std::string format = "vdb";      // vdb | nrrd | nii
  bool blend = false;              // blended joints (skinning near joints + edge fill)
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

/// Writes DIR/frame_0001.<ext> ... atomically (all frames or none; older frame files of the
/// same extension are replaced). VDB frames are float fog grids "density" (0..1, background 0)
/// with the grid's transform, which Blender's volume import plays as a sequence.
AnimateResult animate_to_files(const Rig& rig, const Clip& clip, const std::filesystem::path& dir,
                               const AnimateOptions& opt, Progress& progress = null_progress());

}  // namespace voxrig
