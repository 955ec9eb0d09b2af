#pragma once
// Grey-value regrowth: a posed volume that keeps the scan's values (docs/method.md, "Grey
// values"; the paper's §7 asks for it).
//
// Every node n of a posed tree has a rigid map T_n(p) = c'_n + R_n (p - c_n) (rest centre c_n,
// posed centre c'_n, its limb's rotation R_n, in world mm).
//  - inverse (ours, the default): every output voxel q of the posed union of balls takes the
//    rest volume's value, sampled trilinearly, at T_m^-1(q), where m is the node whose posed ball
//    holds q with the largest margin r_m - N(q - c'_m) (ties: the smallest node id). No holes, no
//    blur; at the identity pose T_m^-1(q) = q, so it reproduces the rest volume exactly on the
//    regrown object. Deviation: the trilinear weights cover only corners inside the rest
//    regrowth (renormalised), so background never bleeds into a moved limb; chamfer balls are
//    not rotation-invariant, and a sample that lands just outside the rest object with no object
//    corner steps towards its node's centre until it meets one.
//  - forward (the paper's): every rest voxel of each rest ball B(n) is carried by T_n to the
//    nearest output voxel; where several land on one voxel their values are averaged. Rotated
//    limbs get holes (voxels nothing lands on) and overlaps average neighbouring values.
// Labels (GreyOptions::labels, inverse only): a label map is carried without blending: each output
// voxel takes the label of the rest object voxel nearest T_m^-1(q) (of the 8 around it, the one
// with the largest trilinear weight), so a posed label map holds only labels of the input, and at
// the identity pose it is the rest map on the regrown object.
// Outside the posed object the output holds the background value. The output has the rest
// volume's voxel type (integers rounded and saturated).
//
// Complexity: inverse O(sum of ball volumes) for the margins (each node's ball rows, widened by a
// voxel; voxels held only by a rig's join balls search every box again) plus O(output) samples, parallel
// over z slabs (each slab owned by one thread: identical for any thread count); memory 12 bytes a
// voxel of the posed balls' box. A preview at level L does 1/L^3 of the margins and samples. Forward O(sum of rest ball volumes), serial (so the averages
// are summed in one order), 12 bytes a voxel of the grid.
#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig {

struct SkeletonTree;

enum class ValueMapping { inverse, forward };

struct GreyOptions {
  ValueMapping mapping = ValueMapping::inverse;
  double background = 0.0;  // outside the posed object, in the volume's units
  bool labels = false;       // nearest object voxel's value, never a blend (inverse only)
  RegrowOptions regrow;     // ball shape, edge fill and preview level (the metric is the tree's)
  /// The tree's rest regrowth (reconstruct() with every node at its rest voxel, these options at
  /// level 1), which the inverse map samples within. Null: computed on each call; a caller
  /// posing one tree many times (live posing) computes it once.
  const Mask* rest_object = nullptr;
};

/// The rest regrowth GreyOptions::rest_object expects.
Mask rest_object(const SkeletonTree& tree, const RegrowOptions& opt = {});

/// The posed grey volume on the tree's grid (on coarse_geometry(grid, opt.regrow.level) for a
/// preview: the values at every level-th voxel, each sampled from the full-resolution rest
/// volume, so a power-of-two level gives the full-resolution output at those voxels wherever
/// reconstruct() does). Throws InvalidData when `rest` is not on the tree's
/// grid (dims, spacing, origin, direction).
/// @param[out] posed_object  when given, receives the posed union of balls (what reconstruct()
///                           returns), computed once for both
AnyGrid regrow_values(const SkeletonTree& posed, const AnyGrid& rest, const GreyOptions& opt = {},
                      Progress& progress = null_progress(), Mask* posed_object = nullptr);

}  // namespace voxrig
