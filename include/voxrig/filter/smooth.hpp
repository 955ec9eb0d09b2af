#pragma once
// Smoothing by regrowth from a thinner skeleton ([gagvani1998] §7: "a smoother volume can be
// obtained by reconstructing from a skeleton with a higher thinness").
//
// Remove: the object is regrown from its skeletal voxels at TP (default 1 chamfer unit, half the
// skeleton's: higher TP smooths more and loses more of the surface) whose radius exceeds
// `min_radius` (in the DT's unit; default an edge step: 4 chamfer units, or the shortest
// face diagonal in mm for the Euclidean metric). A one-voxel bump, a spur or an isolated voxel is
// a skeletal voxel of radius one face step, whose strict ball holds only itself, and the surface
// voxel under a bump has radius one edge step, whose ball reaches the bump: neither is regrown.
// Strict balls never leave O, so this step only removes voxels.
// Fill (on by default): the background (padded beyond the grid) is regrown from its lossless
// skeleton without the balls up to `min_radius`, and what it no longer covers becomes object:
// one-voxel dents, pits, holes and gaps are filled, and nothing else (the lossless skeleton
// regrows the rest of the background exactly, so the fill adds no surface noise of its own).
// The two steps are the skeleton analogue of a morphological opening followed by a closing.
//
// Complexity: two DTs, two skeleton extractions and two regrowths, each O(N) in the grid (the
// regrowth O(sum of ball volumes / span length)); memory a few masks and one DT.
// Deviation: the paper regrows from the thinner skeleton only; the radius floor and the fill
// step are ours (without them a bump, being a local DT maximum, stays skeletal at any TP).
#include <cstddef>
#include <optional>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/skeleton/thinness.hpp"

namespace voxrig {

struct SmoothOptions {
  /// The skeleton regrown: its metric, and its TP in the DT's unit, the strength (higher removes
  /// more of the surface); unset: half the metric's default (1 chamfer unit, or 1/3 of the
  /// smallest spacing). Its lossless flag is not used (the fill is always lossless).
  SkeletonOptions skeleton;
  std::optional<double> min_radius; // skeletal voxels with DT <= this are dropped; unset: an edge step
  bool fill = true;                 // also smooth the background (fill dents and holes)
  /// The fill by regrowing the background's balls, as defined (slow on large grids). Chamfer
  /// metrics otherwise use an equivalent local test (smooth.cpp); the tests compare the two.
  bool fill_by_regrowth = false;
  void validate() const;            // throws InvalidArgument
};

struct SmoothResult {
  Mask mask;
  std::size_t voxels_before = 0, voxels_after = 0;
  std::size_t added = 0, removed = 0;        // against the input
  std::size_t components_before = 0, components_after = 0;  // 26-connected
  double thinness = 0, min_radius = 0;       // as used, in the DT's unit
};

SmoothResult smooth(const Mask& mask, const SmoothOptions& opt = {}, Progress& progress = null_progress());

}  // namespace voxrig
