#pragma once
// Reading and writing volumes, chosen by file extension.
//
//   .nrrd .nhdr            NRRD, raw or gzip (ITK; .nhdr keeps its data in a detached file)
//   .mha .mhd              MetaImage (ITK; .mhd keeps its data in a detached .raw)
//   .nii .nii.gz           NIfTI-1 (ITK)
//   .vdb                   OpenVDB float grid "density" (fog volume, background 0)
//   .raw                   headerless samples: the layout (dims, type) must be given; with a
//                          layout given, any file is read as raw samples
//   .tif .tiff             TIFF: a multi-page file is a stack of z slices (ITK)
//   .dcm .dicom            one DICOM file (a slice or a multi-frame image) as a series of its own
//   a folder               a DICOM series (slices sorted by position, spacing from the positions,
//                          origin and direction from the headers; GDCM through ITK), or a folder
//                          of 2-D TIFF slices sorted by name
//
// Every reader fills the geometry (method §0) and every writer keeps it. Writes are atomic: a
// failure leaves no file behind. Errors: IoError (cannot open or write), InvalidData (malformed
// or truncated data, sizes that disagree), InvalidArgument (unknown extension, missing layout).
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig {

enum class VolumeFormat { nrrd, nhdr, mha, mhd, nifti, nifti_gz, vdb, raw };

/// Throws InvalidArgument naming the supported extensions.
VolumeFormat format_from_path(const std::filesystem::path& path);
std::string_view to_string(VolumeFormat f);
/// True for the extensions above.
bool is_volume_path(const std::filesystem::path& path);

/// Layout of a headerless .raw file.
struct RawLayout {
  Index3 dims{0, 0, 0};
  VoxelType type = VoxelType::u8;
  std::array<double, 3> spacing{1, 1, 1};  // mm
  std::array<double, 3> origin{0, 0, 0};   // mm
  bool big_endian = false;
  std::size_t header_bytes = 0;  // bytes skipped at the start
};

struct ReadOptions {
  std::optional<RawLayout> raw;  // required for .raw; when set, any file is read as raw samples
  /// Replaces the spacing the file states (TIFF has none medical users trust); mm, > 0.
  std::optional<std::array<double, 3>> spacing;
  std::string series;  // DICOM folder: the SeriesInstanceUID to read; empty = the only one
};

struct WriteOptions {
  bool compress = false;  // gzip for .nrrd/.nhdr/.mha/.mhd (.nii.gz is always compressed)
};

AnyGrid read_volume(const std::filesystem::path& path, const ReadOptions& opt = {});
/// What read_volume reads `path` as: "nrrd", "nifti", ..., "raw", "tiff", "tiff-stack" or "dicom".
std::string source_format(const std::filesystem::path& path, const ReadOptions& opt = {});
void write_volume(const std::filesystem::path& path, const AnyGrid& volume,
                  const WriteOptions& opt = {});

/// A DICOM series or a folder of TIFF slices (every file a .tif/.tiff): read_volume of a folder.
AnyGrid read_folder(const std::filesystem::path& dir, const ReadOptions& opt);

// The backends read_volume and write_volume choose from: io/itk_io.hpp (NRRD, MetaImage, NIfTI),
// io/vdb_io.hpp, io/raw_io.hpp, io/tiff_io.hpp and io/dicom_io.hpp.

}  // namespace voxrig
