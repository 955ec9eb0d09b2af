#pragma once
// The skeleton tree: the exact minimum spanning tree of the complete graph on the skeletal
// voxels (method §3, [gagvani1998] §4).
//
// Edge weight W(u,v) = alpha*|u - v|_2 + (1 - alpha)*|DT(u) - DT(v)| * unit, where unit turns the
// DT into a length: 1/3 voxel for <3,4,5> on an isotropic grid (lengths in voxels); on an
// anisotropic grid lengths are in mm and a chamfer unit is min(spacing)/3 mm; the Euclidean DT is
// already in mm (unit 1, lengths in mm).
//
// Algorithm: Boruvka rounds over a 4-D k-d tree of (alpha*x, alpha*y, alpha*z, (1-alpha)*DT/3):
// W is the norm |dX|_2 + |dD| of those coordinates, so a box's lower bound prunes exactly, and
// a k-d node whose points all lie in one component is skipped. Each round finds, for every
// component, its lightest edge to another component under the strict order
// (W, min id, max id); with that order the MST is unique, Boruvka builds no cycle, and the
// result is identical for any thread count. Exact: the total weight equals Prim's on the
// complete graph (tested). O(n log^2 n) typical, O(n) memory; the paper's complete graph is
// O(n^2) (48.4 s for 977 voxels in 1998).
//
// Two shortcuts keep the result exact. Where the points are dense on their lattice, a Kruskal pass
// over the pairs within one diagonal step joins most of them first (such an edge, lighter than
// alpha times that step, is in every MST). And on any lattice (skeletal voxels are on one), each
// round reads a point's 26 lattice neighbours before it searches: every other point is at least
// two steps away, so a foreign neighbour lighter than alpha * 2 steps is the point's lightest
// foreign edge, and where none is, that bound often shows the point cannot be its component's
// best. On the skeletons of a neurite label map, a third fewer points search.
//
// Threshold culling (the paper's sparse-graph option) limits edges to |u - v| <= cull_distance;
// the result may then be a forest, and says so (components > 1).
//
// Root (choice): the vertex of largest DT, ties to the smallest (k, j, i). Node ids: breadth-first
// from the root, children in raster order, so a parent's id is always smaller than its child's
// and id 0 is the root. Further components follow, each rooted the same way.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/skeleton/thinness.hpp"

namespace voxrig {

struct TreeOptions {
  double alpha = 0.9;                  // connectivity parameter, [0, 1]
  std::optional<double> cull_distance; // threshold culling: longest edge, voxels (mm if
                                       // anisotropic); unset = exact tree on the complete graph
  void validate() const;               // throws InvalidArgument
};

struct TreeNode {
  Index3 voxel;      // rest voxel (full-grid index)
  Vec3 position;     // current centre, index space (== voxel at rest)
  double dt = 0;     // radius in the metric's unit (chamfer units: integer at rest; mm for the
                     // Euclidean metric); pose edits may scale it
  int parent = -1;   // neighbour towards the root, -1 at a root
  bool cmb = false;  // centre of a maximal ball (lossless skeletons)
  /// The rotation of the node's limb in world axes (identity at rest). With the rest centre
  /// `voxel` and the posed centre `position` it is the node's rigid map
  /// T(p) = position + R (p - voxel) (in world mm), which grey-value regrowth inverts.
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  /// A bridging ball the rig added where two neighbouring balls did not touch (rig/rig.hpp);
  /// its voxel is an object voxel and its radius the rest DT there.
  bool bridge = false;
};

/// How far a rig joint's bone may turn from its rest direction: a cone about it (swing, degrees)
/// and a twist range about the bone itself (degrees). The rest pose (no turn) is always inside.
struct JointLimits {
  double cone = 180;         // half-angle, [0, 180]
  double twist_min = -180;   // [-180, 0]
  double twist_max = 180;    // [0, 180]
};

/// One joint of a rig, as saved in the tree file: the tail of the bone that hangs from `parent`.
struct RigJoint {
  std::string name;          // readable and stable ("root", "left_inf.1", "left_inf.tip")
  std::string kind;          // root, branch, end or bend
  int node = -1;             // the tree node it sits on
  int parent = -1;           // index of the parent joint, -1 at a root
  double significance = 0;   // of its limb (branch measure) or bend (turning, degrees); 0 at roots
  JointLimits limits;
};

/// The rig a tree carries (rig/rig.hpp builds it): the joints an animator poses, which edges
/// join different pieces of the object (never bridged or filled), and the parameters it was
/// built with. Joints are in node order, parents first; joints[0] is the main root.
struct TreeRig {
  std::vector<RigJoint> joints;
  std::vector<int> cuts;      // nodes whose edge to their parent crosses between object pieces
  double significance = 1.0;  // the pruning threshold it was built with
  int bones = 48;             // the bone budget it was built with
  double bend = 1.0;          // bend tolerance, in radii
  bool blend = true;          // poses blend the bone transforms near joints
};

/// What a skeleton tree, and a .vxs file, record about their source: the grid, the metric the
/// radii are measured in, the skeleton's thinness and mode, the tree's alpha and culling, and the
/// object's size. One struct, so that a tree, a file's header and the options that rebuild them
/// are copied as one.
struct Provenance {
  Geometry grid;
  Metric metric;  // what dt is measured in and the balls regrow in
  double thinness = 2.0;
  double alpha = 0.9;
  bool lossless = false;
  std::optional<double> cull_distance;
  std::uint64_t object_voxels = 0;

  /// Of a skeleton and the tree options its tree is spanned with.
  static Provenance of(const Skeleton& s, const TreeOptions& tree);
  /// Of resolved skeleton options and tree options, for an object of `objects` voxels on `grid`.
  static Provenance of(const Geometry& grid, const ResolvedSkeleton& skeleton, const TreeOptions& tree,
                       std::uint64_t objects);
  /// The options that rebuild the same skeleton and tree from the object.
  SkeletonOptions skeleton_options() const;
  TreeOptions tree_options() const;
  /// An empty skeleton carrying this record's grid, metric, thinness, mode and object size.
  Skeleton skeleton_header() const;
};

struct SkeletonTree : Provenance {
  int root = 0;
  std::vector<TreeNode> nodes;
  std::vector<int> roots;     // one per component; roots[0] == root
  double total_weight = 0.0;  // sum of W over the tree edges
  std::optional<TreeRig> rig;  // present in a rig file (voxrig rig)

  std::size_t components() const { return roots.size(); }
  /// Children lists derived from the parents.
  std::vector<std::vector<int>> children() const;
  /// Tree neighbours (parent and children) of every node.
  std::vector<std::vector<int>> adjacency() const;
};

/// A weighted edge of the spanning forest, in input-point indices.
struct WeightedEdge {
  int u, v;
  double w;
};

/// Points for the MST: positions in length units and DT in its own unit.
struct MstPoints {
  std::vector<Vec3> position;  // length units (voxels or mm)
  std::vector<double> dt;      // the DT's unit
  double dt_length = 1.0 / 3;  // length of one DT unit
};

/// W(u,v) exactly as every MST routine here computes it.
double edge_weight(const MstPoints& p, double alpha, int u, int v);

/// Minimum spanning forest (a tree unless culling splits it), edges sorted by (u, v), u < v.
std::vector<WeightedEdge> minimum_spanning_forest(const MstPoints& points, double alpha,
                                                  std::optional<double> cull_distance = {},
                                                  Progress& progress = null_progress());

/// Reference: Prim's algorithm on the complete graph, O(n^2). For tests and small inputs.
std::vector<WeightedEdge> prim_complete_graph(const MstPoints& points, double alpha);

/// Builds the skeleton tree of a skeleton.
SkeletonTree build_skeleton_tree(const Skeleton& skeleton, const TreeOptions& opt = {},
                                 Progress& progress = null_progress());

/// The MST points of a skeleton in the units the tree uses (voxels for the chamfer metric on an
/// isotropic grid, mm otherwise).
MstPoints mst_points(const Skeleton& skeleton);

}  // namespace voxrig
