#pragma once
// Small volume filters shared by the renderer and the shape metrics.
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

}  // namespace voxrig
