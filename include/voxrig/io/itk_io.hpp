#pragma once
// NRRD (.nrrd, .nhdr), MetaImage (.mha, .mhd) and NIfTI-1 (.nii, .nii.gz) through ITK, with the
// geometry each format states (spacing, origin, direction in ITK's LPS world). Detached data files
// are checked before ITK reads them (a device, a folder or a size that disagrees is named).
#include <filesystem>

#include "voxrig/core/grid.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig {

AnyGrid read_itk(const std::filesystem::path& path, VolumeFormat f);
/// Writes `v` into `staged` in format f (gzip when `compress`; .nii.gz always is).
void write_itk(const std::filesystem::path& staged, const AnyGrid& v, VolumeFormat f, bool compress);

}  // namespace voxrig
