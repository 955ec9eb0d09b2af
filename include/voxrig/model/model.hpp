#pragma once
// Modelling from a skeleton: a volume from a hand-written skeleton of nodes (positions, radii)
// and edges, radii interpolated along each edge ([gagvani1998] §7 names modelling from
// skeletons: a user makes a character without a scan, then rigs and animates it like any volume).
//
// The object is the union, over edges, of the spheres centred on the segment with the radius
// interpolated linearly along it (a "round cone": the convex hull of the two end spheres when
// neither holds the other), and over nodes without edges of their spheres:
//   q is inside iff  max over t in [0,1] of  r(t) - |S (q - c(t))|_2  > 0,
// with c(t) = a + t (b - a), r(t) = r_a + t (r_b - r_a), S = diag(spacing) for models in mm
// (the identity for models in voxels). The maximum has a closed form (the function is concave
// in t): with the projection s and the distance h of q to the line, length L and k = r_b - r_a,
// t* = clamp(s + k h / (L sqrt(L^2 - k^2)), 0, 1) when |k| < L, else the larger end. With equal
// radii this is the capsule |q - segment| < r, tested with squared lengths, so a two-node
// capsule equals its analytic voxelisation exactly.
//
// Complexity: O(sum over edges of the voxels in each edge's bounding box), parallel over z
// slabs; memory one mask. Refused: a cycle, an edge to itself or to an unknown node, duplicate
// ids, a negative or non-finite radius, a model whose object misses its grid.
// Deviation: the paper grows balls on the skeleton's voxels; a model's nodes are free points, so
// the round cone is sampled exactly instead.
#include <filesystem>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"

namespace voxrig {

struct ModelNode {
  std::string id;  // as the file names it (its index when it gives none)
  Vec3 position;   // index space (voxels) or world mm, as `in_mm` says
  double radius = 0;
};

struct ModelSkeleton {
  Geometry grid;
  bool in_mm = false;  // positions world mm and radii mm; else index space and voxels
  std::vector<ModelNode> nodes;
  std::vector<std::array<int, 2>> edges;  // node indices
  /// Throws InvalidData: cycles, self edges, unknown nodes, bad radii, bad grid.
  void validate() const;
};

/// Reads a "voxrig-model" JSON file (docs/modelling.md). Throws InvalidData naming the field.
ModelSkeleton read_model(const std::filesystem::path& path);
ModelSkeleton parse_model(const std::string& text, const std::string& source);

/// The volume of a model on its grid, uint8 0/1. Throws InvalidData when it is empty there.
Mask model_volume(const ModelSkeleton& model, Progress& progress = null_progress());

}  // namespace voxrig
