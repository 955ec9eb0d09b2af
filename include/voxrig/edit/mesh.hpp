#pragma once
// The surface of a mask as a triangle mesh, and its compact binary form for the editor's page.
//
// Computes: the boundary of the object voxels as an iso-surface in world space (mm):
// OpenVDB's volumeToMesh [OpenVDB, tools/VolumeToMesh.h] polygonises the 0/1 mask at 0.5 (marching
// cubes with shared vertices), quads are split into triangles wound so that normals point out of
// the object, and `smoothing` rounds of Taubin's lambda|mu smoothing (lambda 0.5, mu -0.53 over the
// mesh edges [taubin1995]) round the voxel stairs off without shrinking the object.
// smoothing = 0 keeps the marching-cubes surface. A surface of more boundary faces than the
// triangle budget allows is polygonised on blocks of stride^3 voxels (the object's share of each,
// at 0.5): the same surface, coarser, placed where the voxels are.
// Complexity: O(surface voxels) time and memory, in parallel (TBB).
// Deviations: none; the mesh is for display, not a measurement (volumes stay voxels).
//
// Binary form (little-endian), "VXM1":
//   char magic[4] = "VXM1"; uint32 vertices; uint32 triangles; float32 min[3]; float32 max[3];
//   uint16 position[3 * vertices]   (world = min + q / 65535 * (max - min))
//   uint16 pad to a multiple of 4 bytes (0 or 2 bytes)
//   uint32 index[3 * triangles]
// About 6 bytes a vertex and 12 a triangle; positions are exact to (max - min) / 131070.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"

namespace voxrig {

struct SurfaceMesh {
  std::vector<std::array<float, 3>> vertices;     // world, mm
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

struct MeshOptions {
  int smoothing = 8;  // Taubin smoothing rounds (0 = the marching-cubes surface as it is)
  double adaptivity = 0.0;  // volumeToMesh's: 0 = uniform, up to 1 = large polygons where flat
  /// About how many triangles at most (0 = no limit): a larger surface is meshed from the
  /// object's share of 2^3, 3^3, ... voxel blocks instead, for a page to draw it at ease.
  std::size_t max_triangles = 600000;
  void validate() const;  // smoothing 0..20, adaptivity [0, 1]; throws InvalidArgument
};

/// The surface of the non-zero voxels of `mask` (empty for an empty mask).
SurfaceMesh mask_surface(const Mask& mask, const MeshOptions& opt = {}, Progress& progress = null_progress());

/// The "VXM1" bytes of a mesh.
std::string encode_mesh(const SurfaceMesh& mesh);

}  // namespace voxrig
