#pragma once
// Every label's chamfer distance transform at once, over a whole label map.
//
// Computes, for every voxel of an integer label map, the chamfer distance (any mask of
// metric.hpp's ChamferWeights, <3,4,5> on an isotropic grid) to the nearest voxel that holds
// another value, positions outside the grid counting as such; voxels of value 0 (background) get
// 0. At a voxel of label L this is exactly the chamfer DT of the mask "value == L" that
// chamfer_field() computes on that label alone (on the whole grid or on any box holding the
// label), voxel for voxel: a step of the sweeps reads a neighbour of another value as the
// background it is for L, so each label's sweeps are its own, in the same raster order.
//
// Algorithm: Borgefors' forward and backward raster sweeps of chamfer345.hpp over the whole grid,
// a neighbour of another value read as 0; for masks other than <3,4,5> the same verifying
// propagation as chamfer_field() follows, so the field is the exact cheapest-path distance within
// each label. O(N) time (27 reads a voxel a sweep), N = the grid's voxels; 2 bytes a voxel.
// What it replaces: one DT per label on its own box, which on a dense connectomics cutout costs the
// sum of the labels' boxes (over 200 times the grid on a 512^3 cutout of long branching cells).
//
// Deviations: none. Integer label maps only (labels are compared as stored).
#include <cstdint>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/dt/metric.hpp"

namespace voxrig {

/// The chamfer DT of every label of `labels` (see above); the field has the label map's geometry.
/// Throws InvalidArgument for a float map. A label too thick for 16 bits (check_chamfer_fits()
/// on its box) gets meaningless values of its own and leaves every other label's exact.
DistanceField label_chamfer_field(const AnyGrid& labels, const ChamferWeights& weights, Progress& progress = null_progress());

}  // namespace voxrig
