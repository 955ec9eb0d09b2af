#pragma once
// A centreline tree: the skeleton tree reduced to one tree-shaped centreline per piece of the
// object, as neuron tools (SWC: kimimaro, navis, neuroglancer, NEURON) expect, with no sheets.
//
// What it computes, from the exact skeleton tree (the MST of the skeletal voxels):
//  1. Pieces. Given each node's piece of the object (26-connected components), an edge between
//     two pieces is no part of any branch: each piece's part of the tree stands alone.
//  2. Significance pruning of leaf branches (the chain from an end to the first fork), least
//     significant first, until every branch left is significant. A branch's reach is how far
//     its balls stick out of the balls of the rest of the tree: the largest, over its nodes p,
//     of min over the other kept nodes q of |p - q| + r_p - r_q (mm). Its significance is that
//     reach over the radius of the fork it leaves (at least 2 voxels), and 0 when it reaches
//     less than that radius plus 3 voxels out (its far end then lies within twice a ball's
//     radius plus 3 voxels of the rest: a flat end's corners, a stub). Below `significance` it goes. The rig measures a branch against
//     the one ball it leaves from; a centreline measures it against all of them, because the
//     spanning tree of a thick neurite's skeletal voxels runs many parallel strands along it,
//     each inside its neighbours' balls: they reach nowhere and go, while a branch's far end
//     lies outside every other ball and stays. Queries use bucket grids by radius tier (radii
//     up to 2^k x 2 voxels in cells of twice that), so a few thick balls (somata) do not widen every query.
//  3. A root per piece: its kept node of largest radius (a soma where there is one; ties: the
//     first in the tree's order). Edges point to the root.
//  4. Resampling: walking away from the root, a node is kept when its arc length along the tree
//     from the last kept node reaches `step` times that node's radius (at least 3 voxels);
//     the root, forks and ends are always kept. Kept nodes are tree nodes, so every node lies on
//     a skeletal voxel of its own object, with its exact DT as radius. The least step is 3
//     voxels: a thin neurite (radius 1) gets a node every 3 voxels, not every one.
// The result is a SkeletonTree (one root per piece, parents first) with the input's grid,
// metric and provenance; `total_weight` is the sum of its edges' lengths in mm.
//
// Complexity: O(n log n) for the heap, times the nodes near each measured chain; O(n) for the
// rest. Deviations: beyond the method.
#include <cstddef>
#include <vector>

#include "voxrig/core/progress.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct CenterlineTreeOptions {
  double significance = 1.0;  // leaf branches reaching less than this many radii out are pruned, >= 0
  double step = 1.0;          // resampling step in local radii, > 0 (at least 3 voxels)
  void validate() const;      // throws InvalidArgument
};

struct CenterlineTreeStats {
  std::size_t pruned_branches = 0;
  std::size_t pieces = 0;  // components of the result (roots)
};

/// The centreline tree of `tree`. `piece` is empty (the tree's own components are the pieces)
/// or holds one piece id per node. Throws InvalidArgument for bad options or a `piece` of the
/// wrong size, InvalidData for a tree without nodes.
SkeletonTree centerline_tree(const SkeletonTree& tree, const std::vector<int>& piece = {},
                             const CenterlineTreeOptions& opt = {}, CenterlineTreeStats* stats = nullptr,
                             Progress& progress = null_progress());

}  // namespace voxrig
