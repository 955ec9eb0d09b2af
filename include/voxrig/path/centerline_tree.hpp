#pragma once
// A centreline tree: the skeleton tree reduced to one tree-shaped centreline per piece of the
// object, as neuron tools (SWC: kimimaro, navis, neuroglancer, NEURON) expect, with no sheets.
//
// What it computes, from the exact skeleton tree (the MST of the skeletal voxels):
//  1. Pieces. Given each node's piece of the object (26-connected components), an edge between
//     two pieces is no part of any branch: each piece's part of the tree stands alone.
//  2. Significance pruning, the rig's (rig.hpp, step 2, without a bone budget): a leaf branch
//     whose balls reach less than `significance` radii of its base's ball beyond that ball (or
//     less than 3 voxels) is pruned, least significant first, until every branch left is
//     significant. On a thick neurite the many short branches of its medial surface reach no
//     farther than the ball they leave from, and go; a limb (a dendrite's branch, a long spine)
//     reaches beyond it, and stays.
//  3. A root per piece: its kept node of largest radius (a soma where there is one; ties: the
//     first in the tree's order). Edges point to the root.
//  4. Resampling: walking away from the root, a node is kept when its arc length along the tree
//     from the last kept node reaches `step` times that node's radius (at least one voxel);
//     the root, forks and ends are always kept. Kept nodes are tree nodes, so every node lies on
//     a skeletal voxel of its own object, with its exact DT as radius.
// The result is a SkeletonTree (one root per piece, parents first) with the input's grid,
// metric and provenance; `total_weight` is the sum of its edges' lengths in mm.
//
// Complexity: O(n log n) for the pruning (n tree nodes), O(n) for the rest.
// Deviations: beyond the method; the pruning is the rig's.
#include <cstddef>
#include <vector>

#include "voxrig/core/progress.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct CenterlineTreeOptions {
  double significance = 1.0;  // leaf branches reaching less than this many radii out are pruned, >= 0
  double step = 1.0;          // resampling step in local radii, > 0 (at least one voxel)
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
