#pragma once
// OpenVDB files (.vdb): a volume as a float fog grid "density" (0..1 for masks, background 0)
// with the grid's index-to-world transform, which Blender, Houdini and OpenVDB's tools read;
// several named grids in one file; and the size OpenVDB stores a mask in, for comparisons.
// Reading takes a float, double or bool grid named "density" (else the file's only grid), walked
// leaf by leaf with every count checked against the file (vdb_walk, private to src/io).
#include <filesystem>
#include <cstdint>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig {

AnyGrid read_vdb(const std::filesystem::path& path);
/// Writes `v` into `staged` (the caller renames it into place: write_volume does).
void write_vdb(const std::filesystem::path& staged, const AnyGrid& v);

/// Bytes of a mask as OpenVDB stores it most compactly: a pruned bool grid, zip-compressed
/// (written to a temporary file and measured; for comparisons, not a format voxrig reads).
std::uintmax_t vdb_mask_bytes(const Mask& mask);

/// One float grid of a multi-grid VDB file: `grid`'s voxels as float32, active where `active`
/// is non-zero when given (values of 0 included), else where the value is non-zero.
struct VdbGrid {
  std::string name;
  const AnyGrid* grid = nullptr;
  const Mask* active = nullptr;
};
/// Writes several fog-volume grids into one .vdb, atomically like write_volume. All grids lie
/// on one grid (dims, spacing, origin, direction; else InvalidArgument) and carry its
/// index-to-world transform. {"density", mask} alone writes what write_volume writes.
void write_vdb_grids(const std::filesystem::path& path, const std::vector<VdbGrid>& grids);

}  // namespace voxrig
