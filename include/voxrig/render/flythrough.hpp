#pragma once
// Virtual endoscopy: perspective views from inside the regrown object along a centreline, and
// the fly-through video they make (method §7, automatic path navigation).
//
// What it renders: the lumen is the object regrown from the tree's balls (cropped to their
// bounding box), smoothed by a Gaussian (sigma 1.2 voxels) so the wall shows no voxel steps. A
// ray leaves the camera inside the lumen and stops where the smoothed mask falls below 1/2
// (refined by bisection). It advances by sphere tracing on the exact Euclidean DT of that
// smoothed lumen: from a point whose nearest voxel lies D from the nearest outside voxel centre,
// the wall is at least D - 2.6 voxels away (0.87 to the nearest voxel, 1.73 for the wall's cell),
// and steps are two voxels near the wall (an outside sliver thinner than that may be stepped
// over), so a ray costs about 15 samples. The wall is
// lit by a headlight at the camera (diffuse + specular, falling off with distance as an
// endoscope's light does, never as dark as a ray that leaves the lumen, which is black). Drawn
// over it: the tree's nodes and edges ahead of the camera, faintly, where the wall does not hide
// them; an inset of the whole object (orthographic, shaded) with the path and the camera's place
// and heading; and the arc length and radius.
//
// The camera is the sample's frame: eye at the sample, looking along `forward`, `up` up; the
// field of view is vertical. Complexity: O(pixels x steps), steps ~ path radius / wall distance
// (logarithmic near the wall); parallel over rows (TBB), identical for any thread count.
#include <filesystem>
#include <memory>

#include "voxrig/core/progress.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/render/image.hpp"

namespace voxrig {

struct FlyThroughOptions {
  int width = 512, height = 512;  // pixels, 2..8192 (even, for H.264)
  double fov = 70;                // degrees, vertical, (10, 150)
  double fps = 25;                // video frame rate, (0, 240]
  bool tree_ahead = true;         // the skeleton tree, faint, where visible
  bool inset = true;              // the overview with the camera's place
  bool label = true;              // arc length and radius
  void validate() const;          // throws InvalidArgument
};

class EndoscopyRenderer {
 public:
  /// Regrows the tree's object and prepares the DT, the smoothed copy and the overview.
  EndoscopyRenderer(const SkeletonTree& tree, const Centerline& path, const FlyThroughOptions& opt,
                    Progress& progress = null_progress());
  ~EndoscopyRenderer();
  /// The view from sample i of the path. Thread-safe (const, no state written).
  Image frame(std::size_t i) const;
  /// The same with each pixel's distance (mm) to the wall along its ray (+inf where none).
  Image frame(std::size_t i, std::vector<float>* depth) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Renders one frame per path sample and encodes them (.mp4 or .gif, atomic).
void write_fly_through(const std::filesystem::path& video, const SkeletonTree& tree, const Centerline& path,
                       const FlyThroughOptions& opt, Progress& progress = null_progress());

}  // namespace voxrig
