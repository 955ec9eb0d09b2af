#pragma once
// Regrowing the volume from balls around the (possibly moved) skeleton (method §4,
// [gagvani1998] §5).
//
// Each node n contributes the strict ball B(n) = { q in Z^3 : N345(q - c_n) < r_n } (chamfer
// units); the object is their union. Strict, because a background voxel q always has
// N345(q - p) >= DT(p): strict balls never leave O at rest, so the union over all object voxels
// is exactly O and over any subset it is a subset of O.
//
// The paper's scan fill tests every voxel of the box c +- ceil(r/3). We fill whole x-spans
// instead: for a row at offsets (u, v) from the centre, N345 = 2 max(t, m) + t + s with
// m = max(u, v), s = u + v, so the span half-width has a closed form. Integer centres and radii
// use integer arithmetic only (as the paper); real centres (posed limbs) use the real-valued N345
// of the offset, which is what keeps moved limbs smooth (choice: the paper does not say).
// Optional Euclidean balls: |q - c|_2 < r/3.
//
// Other metrics (metric.hpp): anisotropic chamfer balls test the exact integer path cost
// (ChamferDistanceTable) for integer centres and the mask's polyhedral norm for real ones;
// Euclidean balls are |S(q - c)|_2 < r in mm, ellipsoids in index space, tested for integer
// centres with the very expression the EDT minimised (squared_distance), so the union over all
// object voxels is exactly O for every metric and spacing.
//
// Complexity: O(sum of ball volumes / span length + output size); parallel over z slabs, each
// slab owned by one thread, so the result is identical for any thread count.
#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/dt/metric.hpp"

namespace voxrig {

struct SkeletonTree;

struct Ball {
  Vec3 centre;    // index space
  double radius;  // the metric's DT unit (chamfer units, or mm)
};

enum class BallShape { chamfer345, euclidean };

struct RegrowOptions {
  /// The metric the radii are in (reconstruct() takes the tree's own).
  Metric metric = Metric::chamfer345();
  /// For chamfer metrics: the mask's balls, or Euclidean balls |q - c|_2 < r/3 (index space).
  /// Ignored for the Euclidean metric, whose balls are always Euclidean.
  BallShape shape = BallShape::chamfer345;
  /// Blended joints: along every tree edge between neighbouring skeletal voxels (rest length
  /// <= 2 voxels) that a pose stretched, add balls interpolated in centre and radius every half
  /// voxel, so the outside of a bend has no cracks.
  bool fill_stretched_edges = false;
  /// Previews (reconstruct() and regrow_values() only): regrow on coarse_geometry(grid, level),
  /// every level-th voxel of the tree's grid. For a power of two and the <3,4,5> chamfer or the
  /// Euclidean metric this is exactly the full-resolution regrowth at those voxels (the ball
  /// tests scale without round-off); anisotropic chamfer masks test integer centres by path
  /// cost at full resolution and by the mask's norm here, so a ball may differ on its boundary.
  int level = 1;
};

/// The grid of every `level`-th voxel of `grid`: ceil(n / level) voxels a side, level times the
/// spacing, the same origin and direction, so coarse voxel i lies on fine voxel level * i.
/// Throws InvalidArgument unless 1 <= level <= 64.
Geometry coarse_geometry(const Geometry& grid, int level);

/// What a ball's radius is multiplied by on coarse_geometry(grid, level): chamfer radii count
/// voxel steps (1 / level); Euclidean radii are mm, which the coarse spacing scales already (1).
double coarse_radius_scale(const Metric& metric, int level);

/// Union of the balls on `grid` as a 0/1 mask. Balls may reach outside the grid (clipped).
Mask regrow(const Geometry& grid, std::span<const Ball> balls, const RegrowOptions& opt = {},
            Progress& progress = null_progress());

/// Regrows a skeleton tree at its current node positions and radii (on coarse_geometry(tree.grid,
/// opt.level) when opt.level > 1).
Mask reconstruct(const SkeletonTree& tree, const RegrowOptions& opt = {},
                 Progress& progress = null_progress());

/// The balls of a tree (position, dt of every node), plus the edge fill when asked. A tree that
/// carries a rig also gets the rig's joins: along every edge that is not a cut, each voxel of
/// the segment between the two centres (sampled every half voxel, rounded) that neither ball
/// holds gets a ball of its own (radius interpolated, at least the voxel itself), so the
/// regrowth of a rig has the object's pieces in any pose. At rest the rig's bridges already
/// cover every edge and nothing is added.
std::vector<Ball> balls_of(const SkeletonTree& tree, bool fill_stretched_edges = false);

/// Whether a voxel lies in a ball, as regrow() fills it (strict; a voxel within 1e-6 of the
/// boundary counts as outside, so a "true" is never wrong).
class BallTest {
 public:
  BallTest(const Metric& metric, const Geometry& grid);
  bool contains(const Ball& b, const Index3& q) const;
  const Metric& metric() const { return metric_; }

 private:
  Metric metric_;
  std::array<double, 3> s2_{1, 1, 1};
  std::shared_ptr<ChamferNorm> norm_;
};

/// Appends to `out` the balls that join balls a and b along the segment between their centres
/// (the rule balls_of() uses for rigs).
void add_edge_fill(const BallTest& test, const Geometry& grid, const Ball& a, const Ball& b, std::vector<Ball>& out);

/// Quality of a regrowth against the reference object (method §4).
struct Quality {
  std::size_t object = 0;     // voxels in the reference
  std::size_t rebuilt = 0;    // voxels in the regrowth
  std::size_t missing = 0;    // in the reference, not rebuilt
  std::size_t extra = 0;      // rebuilt, not in the reference
  double dice = 1.0;          // 2|A and B| / (|A| + |B|); 1 for two empty masks
};

/// Throws InvalidData when the grids differ in dims.
Quality compare(const Mask& reference, const Mask& rebuilt);

}  // namespace voxrig
