#pragma once
// The exact Euclidean distance transform on an anisotropic grid.
//
// Computes EDT(p) = min over background q of |S (p - q)|_2 in mm (S = diag(spacing)), with every
// position outside the grid counted as background (the grid is as if padded with one background
// layer), EDT = 0 on the background.
//
// Algorithm: three separable passes over exact squared distances [felzenszwalb2012]: along x the
// squared distance to the nearest background voxel of the row; along y and then z the lower
// envelope of parabolas f(q) + s_a^2 (t - q)^2. O(N) time for N voxels of the object's bounding
// box, rows in parallel (TBB); memory 8 bytes a voxel of that box (squared mm, double).
//
// Exactness: each pass takes the minimum of the same floating-point expression the ball tests use
// (squared_distance() below, summed in x, y, z order), so the field is that expression's exact
// minimum over the background. The envelope's choice at each sample is confirmed against its two
// neighbours in the envelope by direct comparison, so rounding in the intersection abscissas can
// never pick a farther site. Deviation: none from the definition; the paper has no Euclidean DT.
#include <array>
#include <cstdint>
#include <cstddef>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"

namespace voxrig {

/// Squared lengths of the three axis steps, s_a^2 (mm^2).
using SquaredSpacing = std::array<double, 3>;
SquaredSpacing squared_spacing(const std::array<double, 3>& spacing);

/// |S d|^2 for an integer offset, in the one order every Euclidean routine uses.
inline double squared_distance(const SquaredSpacing& s2, long dx, long dy, long dz) {
  const double x = s2[0] * double(dx * dx);
  const double y = s2[1] * double(dy * dy);
  const double z = s2[2] * double(dz * dz);
  return (x + y) + z;
}

/// The radius of the strict ball of squared radius d2, chosen so the one ball test
/// `squared_distance(..) < r * r` holds exactly for the offsets with squared distance < d2 up to
/// rounding and never for one at d2 (r * r <= d2 in floating point; the largest such r).
double euclidean_radius(double d2);

/// Squared EDT over the object's bounding box grown by one voxel on each side (the outer layer is
/// background). Internal currency of the skeleton step.
struct EuclideanField {
  Geometry grid;                // geometry of the full input grid
  Index3 offset{0, 0, 0};       // full-grid index of stored voxel (0,0,0) (may be -1)
  Index3 dims{0, 0, 0};         // stored box, x fastest
  SquaredSpacing s2{1, 1, 1};   // squared spacing used
  VoxelVector<double> d2;       // squared mm, 0 = background

  std::size_t index(int i, int j, int k) const {
    return std::size_t(i) + std::size_t(dims[0]) * (std::size_t(j) + std::size_t(dims[1]) * std::size_t(k));
  }
  /// Squared EDT at a full-grid voxel; 0 outside the stored box.
  double at2(int i, int j, int k) const;
  /// EDT in mm over the full grid, float32.
  Grid<float> to_grid() const;
};

/// The reduced discrete medial axis of the Euclidean DT: flags over the field's box (1 = keep)
/// marking, for every object voxel x, a ball centre p of largest power r_p^2 - |S(x - p)|^2 at x
/// (ties to the first in raster order). Every object voxel lies in the ball of the centre that
/// wins at it, so the flagged balls rebuild the object; the set is that of the power diagram's
/// non-empty cells restricted to the lattice [coeurjolly2007]. Separable upper envelopes of
/// parabolas, O(N) time, 12 bytes a voxel of the box. `winners`, when given, receives for every
/// object voxel of the box the box index of the centre that wins at it (what it flagged).
std::vector<std::uint8_t> euclidean_medial_axis(const EuclideanField& field, Progress& progress = null_progress(),
                                                std::vector<std::uint32_t>* winners = nullptr);

/// @param[in] mask  nx*ny*nz, x fastest, non-zero = object; its spacing is used
EuclideanField euclidean_field(const Mask& mask, Progress& progress = null_progress());

/// EDT in mm with the mask's geometry (float32): euclidean_field(mask).to_grid(), bit for bit,
/// computed in the output alone. Passes x and y run one xy-plane at a time while it is in cache,
/// each voxel of the output holding the steps (dx, dy) to the site that wins in its plane (16
/// bits each) instead of a float; pass z rebuilds s_x^2 dx^2 + s_y^2 dy^2 from them by the
/// field's own expression and writes float(sqrt(d2)). O(N) time, no memory beyond the output's
/// 4 bytes a voxel but a few lines of scratch a thread (the field takes 8 bytes a voxel of the
/// object's box, and to_grid() 4 more). Rows or columns longer than 65,533 voxels take the
/// field's path.
Grid<float> euclidean_distance(const Mask& mask, Progress& progress = null_progress());

// ---- The three passes one at a time, for volumes held in chunks ---------------------------------
// A chunked driver (voxrig.dask) runs passes x and y on slabs of whole xy-planes (edt_codes_xy),
// then pass z on whole z columns of the codes (edt_z_from_codes). Where a plane is too large for
// one block, it runs pass x on blocks that hold whole rows, then pass y on blocks that hold whole y
// columns, then pass z on whole z columns, on the squared field (edt_pass_x, edt_pass_line). Every line is taken over the whole
// grid with one background position beyond each end (the grid as if padded), so each value is the
// same floating-point minimum euclidean_field() stores: the driver's field equals it bit for bit,
// whatever the chunking. Blocks are [z][y][x] (x fastest), dims = (nx, ny, nz) of the block;
// each pass is O(block voxels), single-threaded (the driver runs blocks in parallel).

/// Passes x and y of euclidean_distance() on a slab of whole xy-planes: codes[i] = dx | dy << 16,
/// the steps to the site that wins at voxel i in its plane (0 for background). 4 bytes a voxel,
/// half the squared field's 8, for the driver to move between the passes. Rows and columns of at
/// most 65,533 voxels (InvalidArgument beyond; the driver then takes the passes below).
void edt_codes_xy(const Index3& dims, const std::uint8_t* mask, const SquaredSpacing& s2, std::uint32_t* codes);

/// Pass z of euclidean_distance() on whole z columns of those codes: the EDT in mm, bit for bit
/// the in-memory one's (float(sqrt(d2))), or the squared field d2 itself, euclidean_field()'s value.
void edt_z_from_codes(const Index3& dims, const std::uint32_t* codes, const SquaredSpacing& s2, float* out);
void edt_z_from_codes(const Index3& dims, const std::uint32_t* codes, const SquaredSpacing& s2, double* d2);

/// The codes of whole z columns as the slabs of passes x and y left them, without gathering them
/// into one array first: `nz` planes at `data`, x fastest (stride 1), rows `stride_y` and planes
/// `stride_z` codes apart (a view into a slab's array, or a copy of its piece).
struct CodeSlab {
  const std::uint32_t* data;
  int nz;
  std::ptrdiff_t stride_y, stride_z;
};
/// Pass z on columns of dims (nx, ny, nz) held by slabs in z order whose planes add up to nz.
void edt_z_from_codes(const Index3& dims, const std::vector<CodeSlab>& slabs, const SquaredSpacing& s2, float* out);
void edt_z_from_codes(const Index3& dims, const std::vector<CodeSlab>& slabs, const SquaredSpacing& s2, double* d2);

/// Pass x: out = s2x * (steps along the row to its nearest background voxel)^2; `mask` non-zero
/// is object. Every row of the block is a whole row of the grid.
void edt_pass_x(const Index3& dims, const std::uint8_t* mask, double s2x, double* out);

/// Pass y (axis 1) or z (axis 2), in place: d2(t) <- min over q of d2(q) + s2 (t - q)^2 along the
/// axis, the background beyond both ends included. Every line of the block along `axis` is whole.
void edt_pass_line(const Index3& dims, int axis, double s2, double* d2);

/// The EDT in mm of a squared field, as to_grid() rounds it: float(sqrt(d2)).
void edt_finish(std::size_t n, const double* d2, float* out);

}  // namespace voxrig
