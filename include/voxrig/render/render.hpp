#pragma once
// A multi-threaded CPU ray caster for volumes, with a depth-composited skeleton overlay.
//
// Modes:
//  - shaded: the iso-surface of the volume at `iso` (0.5 for a 0/1 mask). Hits are found on
//    the trilinear interpolation of the data (so an orthographic view along an axis at one pixel
//    per voxel has exactly the mask's projection as silhouette), refined by bisection; normals
//    come from the gradient of a Gaussian-smoothed copy (sigma 1.2 voxels), which removes the
//    stair-step voxel look. Blinn-Phong with a key, a fill and a rim light; silhouette pixels
//    get 4 extra samples (anti-aliasing).
//  - mip: maximum intensity along the ray, windowed to grey.
//  - dvr: front-to-back emission-absorption with a colour/opacity transfer function over the
//    window, early ray termination at 99% opacity.
// Empty space is skipped with a grid of 4^3-voxel blocks. Rays run in parallel (TBB) over rows;
// the image is identical for any thread count.
//
// Camera (choice): world +z is up; azimuth turns about z from +x towards +y, elevation lifts the
// eye above the xy-plane (degrees); the eye looks at the centre of the object's bounding box
// (`fit = object`) or of the grid. Orthographic by default; `scale` is pixels per mm (0 = fit).
// With azimuth -90, elevation 90 (looking down -z), image x runs along +x and image rows along
// -y. Complexity: O(pixels x samples per ray), samples bounded by the occupied blocks.
#include <array>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/render/image.hpp"

namespace voxrig {

struct SkeletonTree;

enum class RenderMode { shaded, mip, dvr };
enum class Projection { orthographic, perspective };
enum class Fit { object, grid };

/// A polyline drawn over the view (a centreline), coloured by a value per point (its radius).
struct OverlayCurve {
  std::vector<Vec3> world;     // mm
  std::vector<double> value;   // one per point
};

struct Network;

/// The branches of a centreline network (path/network.hpp) as overlay curves: their samples'
/// world positions, valued by radius (mm).
std::vector<OverlayCurve> network_curves(const Network& net);

/// InvalidData unless an overlay made on grid `overlay` fits a volume on grid `volume`: the same
/// dims. `what` names the overlay's file, `on` the volume's.
void check_overlay_grid(const Geometry& overlay, const Geometry& volume, std::string_view what, std::string_view on);

struct RenderOptions {
  RenderMode mode = RenderMode::shaded;
  int width = 512, height = 512;           // pixels, 1..16384
  double azimuth = 35.0, elevation = 25.0; // degrees
  Projection projection = Projection::orthographic;
  double fov = 30.0;                       // degrees, perspective only, (0, 170)
  double scale = 0.0;                      // pixels per mm, orthographic; 0 = fit the view
  Fit fit = Fit::object;
  /// When set, the camera frames this index-space box (lo, hi voxel centres) instead of the
  /// object's or the grid's: a fixed camera for every frame of an animation.
  std::optional<std::array<Vec3, 2>> frame_box;
  double iso = 0.5;                        // shaded: iso-value in the volume's units
  std::optional<std::array<double, 2>> window;  // mip/dvr value range; default: data min..max
  double opacity = 1.0;                    // dvr: opacity scale (> 0)
  double surface_opacity = -1;             // shaded: [0, 1]; -1 = 1, or 0.35 with an overlay
  Rgb surface_colour{0.86f, 0.63f, 0.40f};
  Rgb background_top{0.20f, 0.23f, 0.28f}, background_bottom{0.04f, 0.04f, 0.06f};
  const SkeletonTree* skeleton = nullptr;  // overlay: nodes coloured by radius, edges, and the
                                           // armature's joints ringed
  bool overlay_nodes = true, overlay_edges = true, overlay_joints = true;
  const std::vector<OverlayCurve>* curves = nullptr;  // overlay: polylines coloured by value
                                           // (blue = smallest of all curves, red = largest),
                                           // drawn in front of the surface
  double node_scale = 1.0;                 // overlay node and edge size factor, (0, 10]
  double step = 0.5;                       // ray step, voxels, (0, 2]
  void validate() const;                   // throws InvalidArgument
};

/// The view: world-space eye and axes. Pixel (x, y) covers [x, x+1) x [y, y+1); its centre is
/// at (x + 0.5, y + 0.5).
struct Camera {
  Vec3 centre, forward, right, up, eye;
  bool orthographic = true;
  double scale = 1;  // orthographic: pixels per mm
  double focal = 1;  // perspective: pixels per unit of tan(angle)
  int width = 0, height = 0;
  /// Ray through image point (px, py): origin and unit direction, world space.
  void ray(double px, double py, Vec3& origin, Vec3& dir) const;
  /// {x, y, depth}: image point and distance (mm) along the ray from its origin.
  std::array<double, 3> project(const Vec3& world) const;
};

/// Precomputed state for one volume (float copy, smoothed copy, block occupancy), reused
/// across views (turntables, figure panels).
class VolumeRenderer {
 public:
  VolumeRenderer(const AnyGrid& volume, RenderMode mode, double iso = 0.5,
                 std::optional<std::array<double, 2>> window = {});
  ~VolumeRenderer();
  VolumeRenderer(VolumeRenderer&&) noexcept;
  /// Renders one view. Thread-safe: const, with no state written, so views may render at once.
  Image render(const RenderOptions& opt, Progress& progress = null_progress()) const;
  /// The same, and each pixel's distance (mm) along its ray to the first surface (shaded), the
  /// half-opacity point (dvr) or the volume (mip) into `depth` (row-major, +inf where none).
  Image render(const RenderOptions& opt, std::vector<float>* depth, Progress& progress = null_progress()) const;
  /// The camera render(opt) uses.
  Camera camera(const RenderOptions& opt) const;

  struct Impl;  // the precomputed state (opaque; public for the ray caster in render.cpp)

 private:
  std::unique_ptr<Impl> impl_;
};

/// The iso-value a shaded view uses when none is given: 0.5 for data in [0, 1] (masks), else the
/// middle of the value range.
double default_iso(const AnyGrid& volume);

/// One-shot rendering.
Image render(const AnyGrid& volume, const RenderOptions& opt, Progress& progress = null_progress());

/// Colour ramp for radii, t in [0, 1]: blue, cyan, green, yellow, red.
Rgb colour_ramp(double t);

}  // namespace voxrig
