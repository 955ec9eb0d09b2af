#pragma once
// Blocks of a volume held in chunks, with a one-voxel halo taken from their neighbours' shells.
//
// What it computes: a chunked driver (voxrig.dask) keeps each block's values where they were made
// and hands a block's neighbours only its *shell*, the voxels on its six faces, which is all a
// one-voxel halo reads. block_shell() cuts the shell out of a block; block_with_halo() rebuilds
// the block inside its halo from the 26 neighbours' shells (a value of its own past the grid).
// Blocks are [z][y][x] (x fastest), dims = (nx, ny, nz) of the block without its halo.
//
// The shell's layout: the x-low face [z][y], the x-high face [z][y], the y-low face [z][x], the
// y-high face [z][x], the z-low face [y][x], the z-high face [y][x]: block_shell_size(dims)
// values, the edges and corners held more than once. The 26 directions run (dz, dy, dx) over
// {-1, 0, 1}^3 in raster order (dz slowest), the centre left out.
//
// Complexity: O(block surface) for the shell, O(block voxels) for the halo's copy.
#include <array>
#include <cstddef>
#include <cstdint>

#include "voxrig/core/grid.hpp"

namespace voxrig {

/// How many values a block's shell holds: 2 (ny nz + nx nz + nx ny).
std::size_t block_shell_size(const Index3& dims);

/// The direction (dx, dy, dz) of neighbour i, i in [0, 26).
Index3 halo_direction(int i);

/// shell <- the block's six faces, in the layout above.
template <class T>
void block_shell(const Index3& dims, const T* values, T* shell);

/// out ((nx+2) (ny+2) (nz+2) values) <- the block inside its halo: halo voxels from the neighbours'
/// shells, `past_grid` where a neighbour's shell is nullptr (no block there). neighbour_dims[i]
/// is neighbour i's block dims (its extents along the axes where the direction is 0 are the block's own).
template <class T>
void block_with_halo(const Index3& dims, const T* values, const std::array<const T*, 26>& shells,
                     const std::array<Index3, 26>& neighbour_dims, T past_grid, T* out);

extern template void block_shell<std::uint16_t>(const Index3&, const std::uint16_t*, std::uint16_t*);
extern template void block_shell<double>(const Index3&, const double*, double*);
extern template void block_with_halo<std::uint16_t>(const Index3&, const std::uint16_t*,
                                                    const std::array<const std::uint16_t*, 26>&,
                                                    const std::array<Index3, 26>&, std::uint16_t, std::uint16_t*);
extern template void block_with_halo<double>(const Index3&, const double*, const std::array<const double*, 26>&,
                                             const std::array<Index3, 26>&, double, double*);

}  // namespace voxrig
