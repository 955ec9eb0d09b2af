#pragma once
// Centrelines through the skeleton tree: the path between two tree nodes, smoothed, resampled
// at a fixed arc-length step, with a radius and a rotation-minimising camera frame per sample
// (method §7, automatic path navigation).
//
// What it computes:
//  1. The tree path between the two nodes (a tree has exactly one), as a polyline of node
//     centres in world mm with the node radii (DT x the metric's mm per unit).
//  2. That polyline densified every h = min(step, smallest spacing) / 2 and smoothed by a
//     Gaussian over arc length whose sigma is `smoothing` x the local radius; beyond its ends the
//     polyline is continued by point reflection, so the ends stay on their nodes and a straight
//     end stays straight. Radii are smoothed with the same weights.
//  3. Clearance: every point must lie at least `clearance` x its radius inside the union of the
//     tree's balls (the regrown object), measured against the largest Euclidean ball inside each
//     node's ball (for <3,4,5>: radius x 3/sqrt(11), the chamfer norm's worst direction). A
//     smoothed point short of that is pulled back towards the unsmoothed polyline (bisection).
//     Where the polyline itself runs outside the balls (a skeleton sparser than its radii),
//     the balls say nothing of the wall and the polyline is kept (such samples are counted).
//  4. Samples every `step` mm of arc length, the last at the end node. The forward vector is the
//     central difference over +-half the local radius; `up` is carried along by parallel transport with the
//     double-reflection method [wang2008], so it never twists about the tangent more than the
//     curve forces (a Frenet frame is undefined on straight parts and flips at inflections).
//     The first `up` is world +z made orthogonal to the tangent (-y, then +x, when the tangent is
//     within 25 degrees of it), or a given vector.
//
// Choices the method leaves open: the default ends are the two ends of the longest path of the
// tree after spur pruning (the armature's pruning) less their thin tails, starting at the end
// with the larger radius;
// point queries pick the nearest tree node in world distance. Tortuosity is VMTK's and Slicer's:
// length / end-to-end distance - 1 (0 for a straight line).
//
// Complexity: O(n) for the tree path, O(m w) for the smoothing (m dense points, w the kernel
// width in points), O(m b) for the clearance (b balls per spatial-hash cell).
//
// [wang2008] W. Wang, B. Juettler, D. Zheng, Y. Liu: Computation of rotation minimizing frames.
//            ACM TOG 27(1), 2008.
#include <array>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct PathOptions {
  double step = 0.5;       // mm between samples, > 0
  double clearance = 0.5;  // least distance from the wall, as a fraction of the local radius, [0, 1)
  double smoothing = 1.0;  // Gaussian sigma as a fraction of the local radius, [0, 4]; 0 = none
  void validate() const;   // throws InvalidArgument
};

struct PathSample {
  Vec3 index;        // real-valued index space
  Vec3 world;        // mm
  double radius_mm;  // local radius (the tree's DT, smoothed along the path)
  double s_mm;       // arc length from the first sample
  Vec3 forward, up;  // orthonormal, world axes; right = forward x up
};

struct Centerline {
  std::vector<int> nodes;  // the tree path, first to last node
  std::vector<PathSample> samples;
  double length_mm = 0;
  double chord_mm = 0;  // distance between the first and the last sample
  double mean_radius_mm = 0, min_radius_mm = 0, max_radius_mm = 0;
  double mean_curvature = 0;  // 1/mm, mean |dT/ds| over the samples
  double max_turn_deg = 0;    // largest angle between successive `up` vectors
  std::size_t adjusted = 0;       // dense points pulled back towards the tree path for clearance
  std::size_t outside_balls = 0;  // samples whose voxel no node's ball holds (sparse skeleton)
  double tortuosity() const { return chord_mm > 0 ? length_mm / chord_mm - 1 : 0; }
};

/// The union of a tree's balls, for clearance and inside tests: a spatial hash of the balls.
/// It refers to the tree, which must outlive it.
class BallSet {
 public:
  explicit BallSet(const SkeletonTree& tree);
  /// Largest c such that the Euclidean ball of radius c about `world` lies inside one node's
  /// ball (a lower bound of the distance to the regrown wall); negative outside every ball.
  double clearance(const Vec3& world) const;
  /// Whether the voxel nearest to the index-space point is regrown (lies in some node's ball).
  bool voxel_inside(const Vec3& index) const;
  /// The regrown voxel nearest to an index-space point (exact among the candidates of the
  /// nearest balls; the point's own voxel when it is inside).
  Index3 nearest_inside_voxel(const Vec3& index) const;
  /// Whether `world` lies inside the inscribed ball of a node for which use(node) holds.
  bool covered(const Vec3& world, const std::function<bool(int)>& use) const;
  /// A node's centre, world mm.
  const Vec3& centre(int node) const { return centre_[std::size_t(node)]; }
  const SkeletonTree& tree() const { return tree_; }

 private:
  const SkeletonTree& tree_;
  std::vector<Vec3> centre_;    // world mm
  std::vector<double> radius_;  // mm, inscribed Euclidean radius
  double cell_ = 1;
  Vec3 lo_;
  Index3 n_{};
  std::unordered_map<std::size_t, std::vector<int>> cells_;  // the cells holding a ball, by index
  double kappa_ = 1;
  ChamferNorm norm_;
  double ball_norm(const Vec3& index_offset) const;  // in DT units
  bool in_ball(int node, const Index3& voxel) const;
  const std::vector<int>* cell_at(const Vec3& world) const;
};

/// The node ids from a to b along the tree. Throws InvalidArgument when they lie in different
/// components of a forest (naming both).
std::vector<int> tree_path(const SkeletonTree& tree, int a, int b);

/// The nodes the centrelines follow (1): the armature's spur pruning, then, shortest first,
/// every leaf chain whose tip lies inside the ball of another kept node (a chain running beside
/// another inside the same tube, as a skeleton two voxels thick has).
std::vector<char> pruned_tree_nodes(const SkeletonTree& tree);

/// The two ends of the longest path (arc length in mm) of the pruned tree, over all
/// components, each moved inwards past the thin tail where a tube's skeleton runs out to its
/// rim (nodes of less than 3/4 of the path's median radius); the end with the larger radius
/// first (ties: the smaller id).
std::array<int, 2> longest_path_ends(const SkeletonTree& tree);

/// The tree node nearest to an index-space point. Throws InvalidArgument when the point lies
/// outside the grid or outside the regrown object (naming the nearest object voxel, in index
/// space, or in mm when `world_units`).
int node_at(const SkeletonTree& tree, const BallSet& balls, const Vec3& index, bool world_units = false);

/// The centreline along a node path (consecutive ids must be tree neighbours).
/// `initial_up`: the first sample's up vector (made orthogonal to the tangent).
Centerline centerline(const SkeletonTree& tree, const BallSet& balls, std::span<const int> nodes,
                      const PathOptions& opt = {}, const std::optional<Vec3>& initial_up = {});

/// The centreline between two tree nodes. Throws InvalidArgument for a == b.
Centerline path_between(const SkeletonTree& tree, int a, int b, const PathOptions& opt = {});

/// The rotation-minimising `up` vectors of a sampled curve (double reflection), starting from
/// `up0` (made orthogonal to the first tangent). Exposed for tests.
std::vector<Vec3> rotation_minimising_up(std::span<const Vec3> points, std::span<const Vec3> tangents, const Vec3& up0);

/// The default first up vector for a tangent: world +z, or -y, or +x, orthogonalised.
Vec3 default_up(const Vec3& tangent);

}  // namespace voxrig
