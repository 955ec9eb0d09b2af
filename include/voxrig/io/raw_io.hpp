#pragma once
// Headerless samples (.raw, or any file given a layout): dims, voxel type, byte order, spacing,
// origin and a header to skip come from RawLayout; the file must hold exactly that many bytes.
#include <filesystem>

#include "voxrig/core/grid.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig {

AnyGrid read_raw(const std::filesystem::path& path, const RawLayout& layout);
/// Writes `v`'s samples, little-endian, into `staged`.
void write_raw(const std::filesystem::path& staged, const AnyGrid& v);

}  // namespace voxrig
