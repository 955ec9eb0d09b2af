#pragma once
// The <3,4,5> chamfer distance transform (method §1).
//
// Computes DT(p) = min over background q of N345(p - q), N345(d) = 3a + b + c for the sorted
// absolute offsets a >= b >= c, in integer "chamfer units" (a face step is 3). Background and
// every position outside the grid have DT 0, so an object touching the border has a boundary
// there.
//
// Methods (they agree voxel for voxel; the tests check it on random volumes):
//  - two_pass: Borgefors' forward and backward raster passes with the two halves of the 3x3x3
//    mask [borgefors1984]. The part of each row that depends on earlier rows is vectorised; only
//    the x-1 term runs as a short serial scan. O(N) time, N = voxels of the object's bounding
//    box; memory 2 bytes a voxel of that box.
//  - peel: the paper's boundary peeling [gagvani1998]: boundary voxels get 3/4/5, then the
//    wavefront relaxes its 26 neighbours with DT(r) = min(DT(r), DT(p) + w) and the modified
//    voxels form the next wavefront, until nothing changes (label-correcting; a variant that
//    visits each voxel once is wrong on a few % of voxels). O(N * passes) time in the worst case,
//    O(N) for convex shapes. Kept as the reference; two_pass is the fast path.
//
// Other weights (the anisotropic chamfer of metric.hpp) run a scalar form of the same two passes,
// then one verifying sweep that re-propagates from any voxel a neighbour could still improve
// (label-correcting, like peel), so the field is the exact cheapest-path distance for any mask.
//
// Deviation from the paper: none in the result. The paper stores the object in an octree; we
// work on the dense bounding box of the object, which is what makes the raster passes fast.
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/metric.hpp"

namespace voxrig {

enum class DistanceMethod { two_pass, peel };

struct Chamfer345Options {
  DistanceMethod method = DistanceMethod::two_pass;
};

/// A chamfer distance field over the object's bounding box grown by one voxel on each side, so
/// every object voxel has all 26 neighbours stored and the outer layer is 0 (background).
/// Internal currency of the skeleton step; use chamfer345() for a full-grid field.
struct ChamferField {
  Geometry grid;               // geometry of the full input grid
  Index3 offset{0, 0, 0};      // full-grid index of stored voxel (0,0,0) (may be -1)
  Index3 dims{0, 0, 0};        // stored box, x fastest
  VoxelVector<std::uint16_t> d;  // chamfer units, 0 = background
  ChamferWeights weights = ChamferWeights::borgefors345();  // the mask the field was computed with

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims[0]) * (std::size_t(j) + std::size_t(dims[1]) * k);
  }
  /// DT at a full-grid voxel; 0 outside the stored box.
  std::uint16_t at(int i, int j, int k) const;
  /// Expands to a full-grid DistanceField.
  DistanceField to_grid() const;
};

/// @param[in] mask  nx*ny*nz, x fastest, non-zero = object
/// @return the field over the object's bounding box (+1 layer); an empty object gives an empty box
ChamferField chamfer345_field(const Mask& mask, const Chamfer345Options& opt = {},
                              Progress& progress = null_progress());

/// The chamfer DT with any integer mask (anisotropic weights from ChamferWeights::for_spacing).
/// Throws InvalidData when the largest possible distance would not fit 16 bits.
ChamferField chamfer_field(const Mask& mask, const ChamferWeights& weights, const Chamfer345Options& opt = {},
                           Progress& progress = null_progress());

/// @param[in] mask  nx*ny*nz, x fastest, non-zero = object
/// @return DT in chamfer units with the mask's geometry
DistanceField chamfer345(const Mask& mask, const Chamfer345Options& opt = {},
                         Progress& progress = null_progress());

// ---- Blocks of a volume held in chunks --------------------------------------------------------
// A chunked driver (voxrig.dask) computes the chamfer DT by relaxing every block against a
// one-voxel halo of its neighbours' current values (0 outside the grid: the background pad), and
// repeats until a round changes nothing. The DT is the cheapest mask path from the background,
// so the fixed point the rounds reach from `chamfer_unknown` is that DT, voxel for voxel the
// field chamfer_field() computes. Rounds: about (largest DT in voxels) / (block width) + 2.

/// The value of an object voxel whose distance is not known yet (larger than any distance that
/// check_chamfer_fits() accepts).
std::uint16_t chamfer_unknown(const ChamferWeights& w);

/// InvalidData when an object with bounding box `box` may have a distance that does not fit 16
/// bits with these weights (chamfer_field()'s own check).
void check_chamfer_fits(const ChamferWeights& w, const Box3& box);

/// One block with its halo, dims = (nx, ny, nz) including the halo, [z][y][x]: `out` = `in` with
/// every interior object voxel (value > 0) lowered to min over its cheapest paths inside the block
/// from any voxel of it (the halo's values fixed, values above chamfer_unknown() taken as it).
/// Returns how many voxels changed. Background (0) stays 0. O(block voxels) per sweep pair;
/// single-threaded.
std::size_t chamfer_relax_block(const Index3& dims, const std::uint16_t* in, std::uint16_t* out, const ChamferWeights& w);

/// The first round's block, from its mask alone (dims without a halo, non-zero = object): out <-
/// the block's cheapest paths from its own background and from the background pad past the grid,
/// on the sides `at_grid_edge` names (x-low, x-high, y-low, y-high, z-low, z-high); toward its
/// neighbours the halo is chamfer_unknown(). Each value is the DT or above it, as the rounds
/// need, and the second round relaxes every block against its neighbours' shells. Returns the
/// block's object box in block coordinates (nullopt: no object), for check_chamfer_fits().
std::optional<Box3> chamfer_block_start(const Index3& dims, const std::uint8_t* mask, const std::array<bool, 6>& at_grid_edge,
                                        const ChamferWeights& w, std::uint16_t* out);

/// A later round's block (dims without a halo): relaxed against the halo block_with_halo() builds
/// from its 26 neighbours' shells (core/block_halo.hpp; nullptr past the grid, the background pad).
/// Writes `out` and returns true when some voxel changed; returns false, `out` untouched, when
/// none did. The halo lives in a buffer the thread keeps: no fresh pages a block.
bool chamfer_block_relax(const Index3& dims, const std::uint16_t* values, const std::array<const std::uint16_t*, 26>& shells,
                         const std::array<Index3, 26>& neighbour_dims, const ChamferWeights& w, std::uint16_t* out);

/// The chamfer norm of a real offset: 2 max|d| + sum |d| (equals 3a + b + c).
inline double n345(double dx, double dy, double dz) {
  dx = dx < 0 ? -dx : dx;
  dy = dy < 0 ? -dy : dy;
  dz = dz < 0 ? -dz : dz;
  double m = dx > dy ? dx : dy;
  m = m > dz ? m : dz;
  return 2 * m + dx + dy + dz;
}
inline int n345(int dx, int dy, int dz) {
  dx = dx < 0 ? -dx : dx;
  dy = dy < 0 ? -dy : dy;
  dz = dz < 0 ? -dz : dz;
  int m = dx > dy ? dx : dy;
  m = m > dz ? m : dz;
  return 2 * m + dx + dy + dz;
}

}  // namespace voxrig
