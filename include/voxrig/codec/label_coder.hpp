#pragma once
// Lossless coding of label volumes (and masks): every voxel's value, by a context model and a
// binary arithmetic coder, the payload of `.vxs` files that keep labels (docs/vxs-format.md).
//
// Computes: a byte string from which decode_labels() rebuilds the volume voxel for voxel, in its
// voxel type (any integer type; the values need not be small or consecutive).
//
// How: the distinct values form a palette. Voxels are visited in raster order; each is predicted
// from its causal neighbours: left (x-1), the row above (y-1) and the previous slice (z-1, rows
// y-1, y, y+1). Where all of them hold the left voxel's label (inside a region), a whole stretch
// is coded at once: one decision "no change in this stretch", or the offset of the first change
// (an adaptive Elias-gamma code); the decoder fills the stretch without visiting its voxels.
// Elsewhere (near boundaries) a voxel is one decision "same as the left voxel", in one of 1,024
// contexts (which neighbours agree with it); else "same as neighbour i" for the distinct
// neighbours in a fixed order; else its palette index, bit by bit in a binary tree of contexts.
// Decisions are coded by an LZMA-style binary range coder with 16-bit probabilities that adapt
// fast at first and then settle (a count per context). Slabs of about 16 Mvoxels are coded
// independently (the first slice of a slab has no previous slice), so both directions run in
// parallel and the result does not depend on the thread count.
//
// Complexity: O(N) time and O(1) memory besides the volume and the output; the constant is small
// inside regions (a comparison scan and a fill) and a few decisions per boundary voxel.
// Deviations: none (this is voxrig's own format). The approach is that of context-modelled
// bi-level image coding (JBIG), carried to three dimensions and to many labels; crackle
// (seung-lab) codes the boundaries as crack codes instead.
#include <cstdint>
#include <span>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"

namespace voxrig {

/// Codes an integer volume. InvalidArgument for a float one.
std::vector<std::uint8_t> encode_labels(const AnyGrid& volume, Progress& progress = null_progress());
/// The same for a mask, without a copy.
std::vector<std::uint8_t> encode_labels(const Mask& mask, Progress& progress = null_progress());

/// Rebuilds the volume on `grid` in voxel type `type`. Throws InvalidData for a damaged body
/// (a value outside the palette, a stretch past its row, bytes missing or left over); it never
/// reads or writes out of bounds.
AnyGrid decode_labels(std::span<const std::uint8_t> body, const Geometry& grid, VoxelType type,
                      Progress& progress = null_progress());

}  // namespace voxrig
