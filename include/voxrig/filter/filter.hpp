#pragma once
// Small volume filters shared by the renderer, the shape metrics and the rig.
#include "voxrig/core/grid.hpp"

namespace voxrig {

/// Separable Gaussian blur (sigma in voxels, kernel radius ceil(2.5 sigma)); outside the grid
/// counts as 0. O(N * sigma), parallel over slices.
Grid<float> gaussian_blur(const Grid<float>& in, double sigma);

/// Number of faces between an object voxel and a background voxel (outside = background):
/// the surface area in voxel faces.
std::size_t boundary_faces(const Mask& m);

/// Surface roughness: voxels a Gaussian blur (sigma) flips at the 0.5 level, per boundary face.
/// Cracks, steps and pile-ups raise it; a smooth shape scores near 0.
double roughness(const Mask& m, double sigma = 1.5);

/// Fills the mask's enclosed cavities of at most `max_voxels` voxels: background pieces
/// (6-connected, the dual of the object's 26) that do not reach the grid's faces. A thresholded
/// scan's noise leaves one- and two-voxel holes inside the object; each holds a pocket of small
/// DT around it, and its skeleton a sheet of thin balls. Object voxels read as 1 after. Returns
/// the voxels filled.
/// O(N): every background voxel is visited by at most one flood, each flood stops past
/// max_voxels + 1 voxels or at a face. Single-threaded.
std::size_t fill_cavities(Mask& m, std::size_t max_voxels);

/// The 3x3x3 majority vote: a voxel is object when at least 14 of the 27 voxels of its
/// neighbourhood (itself included; outside the grid counts as background) are. It removes a
/// surface's voxel-scale speckle (single voxels flipped in or out) and keeps any part at least
/// about 3 voxels thick; a one-voxel wire is thinned or cut. O(N) by separable box counts,
/// parallel over slices.
Mask majority_filter(const Mask& m);

}  // namespace voxrig
