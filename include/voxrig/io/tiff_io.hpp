#pragma once
// TIFF through ITK: a multi-page file is a stack of z slices, a folder of 2-D slices is stacked in
// name order. TIFF has no geometry medical users trust: 1 mm unless the caller's spacing replaces
// it. The page directory chain is walked first, so a truncated stack is refused instead of read as
// fewer slices.
#include <filesystem>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig {

/// A .tif or .tiff file name.
bool is_tiff_path(const std::filesystem::path& path);
AnyGrid read_tiff(const std::filesystem::path& path);
/// The 2-D slices `files` (sorted) of folder `dir`, stacked along z; InvalidData for slices of
/// different sizes or voxel types.
AnyGrid read_tiff_folder(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& files);

}  // namespace voxrig
