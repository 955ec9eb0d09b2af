#pragma once
// Slices: a windowed grey section through a volume with the object's outline over it, and a
// montage of evenly spaced sections. What a user checks grey values with, without NumPy.
//
// A slice is the plane axis = index of the grid (x, y or z), drawn with its in-plane axes the
// other two in grid order (z slice: x right, y down), each voxel a rectangle of its physical
// aspect (spacing), scaled to fit `width` x `height`. Grey values map linearly from window
// [lo, hi] (default: the volume's 1st and 99th percentiles of the slice stack) to black..white.
// The outline is the boundary of the object mask on that slice (voxels of the object with a
// 4-neighbour in the plane outside it), drawn in `outline`. O(pixels + slice voxels).
#include <array>
#include <optional>
#include <string>

#include "voxrig/core/grid.hpp"
#include "voxrig/render/image.hpp"

namespace voxrig {

struct SliceOptions {
  int axis = 2;          // 0 x, 1 y, 2 z
  int index = -1;        // the slice; -1: the middle one
  int width = 512, height = 512;
  std::optional<std::array<double, 2>> window;  // grey values shown black .. white
  Rgb outline{1.0f, 0.55f, 0.1f};
  bool label = true;     // write "z = 54 (81.0 mm)" in a corner
  /// InvalidArgument for an axis outside 0..2, a size outside 16..8192 or an empty window.
  void validate() const;
};

/// Parses "z=54" (an index) into axis and index; with `mm`, "z=81.5" is a world coordinate along
/// that grid axis, rounded to the nearest slice. InvalidArgument when it is not of that form or
/// lies outside the grid.
void parse_slice(const std::string& text, bool mm, const Geometry& grid, SliceOptions& opt);

/// One slice of `volume` (any voxel type), with the outline of `object` (on the same grid) when
/// given. InvalidArgument for an index outside the grid or an object on another grid.
Image render_slice(const AnyGrid& volume, const Mask* object, const SliceOptions& opt);

/// `count` slices evenly spaced along opt.axis (the first and last a step in from the ends) in a
/// grid of about square cells filling width x height, each labelled.
Image render_montage(const AnyGrid& volume, const Mask* object, int count, const SliceOptions& opt);

}  // namespace voxrig
