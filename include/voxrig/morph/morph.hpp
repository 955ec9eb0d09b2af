#pragma once
// Morphing between two volumes through their skeletons ([gagvani1998] §7: interpolating two
// skeletons and regrowing the in-betweens).
//
// Both volumes (on one grid) are skeletonised and their trees built with the same options. Every
// node of A is paired with a node of B and every node of B with one of A:
//  - user pairs (node ids of the two trees) come first;
//  - every other node of A goes to the nearest node of B, and every other node of B to the
//    nearest node of A, after an affine map that takes each object's voxel centroid and per-axis
//    standard deviation onto the other's (so a ball is matched across an ellipsoid, a shape
//    across its moved or scaled copy). Nearest: Euclidean in index space, ties to the smaller id.
// Frame f of N (t = f / (N - 1)) is the union of one ball a pair: centre (1 - t) c_a + t c_b,
// radius (1 - t) r_a + t r_b, regrown like a posed tree. At t = 0 the balls are exactly A's
// nodes, at t = 1 exactly B's, so with lossless skeletons the first frame is A and the last is B
// voxel for voxel.
//
// Complexity: O((n_A + n_B) log) for the pairing (k-d trees), then per frame a
// regrowth of n_A + n_B balls at most; memory the two trees and one frame.
// Deviation: the paper leaves the correspondence open; this nearest-after-moments rule is ours.
#include <array>
#include <filesystem>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct MorphPairing {
  SkeletonTree a, b;
  std::vector<std::array<int, 2>> pairs;  // (node of a, node of b), sorted, no duplicates
  std::size_t user_pairs = 0;
};

/// Pairs the nodes of two trees on one grid. `ma`, `mb` are their objects (for the moments).
/// Throws InvalidData for trees on different grids or a user pair naming a node that is not there.
MorphPairing pair_nodes(SkeletonTree a, SkeletonTree b, const Mask& ma, const Mask& mb,
                        const std::vector<std::array<int, 2>>& user = {});

/// Frame t in [0, 1] of the morph.
Mask morph_frame(const MorphPairing& p, double t, Progress& progress = null_progress());

/// Reads a correspondence file: {"format": "voxrig-correspondence", "pairs": [[a, b], ...]}
/// with node ids of A's and B's trees. Throws InvalidData naming the field.
std::vector<std::array<int, 2>> read_correspondence(const std::filesystem::path& path);

}  // namespace voxrig
