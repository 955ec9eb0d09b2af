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
/// Bytes of a mask as OpenVDB stores it most compactly: a pruned bool grid, zip-compressed
/// (written to a temporary file and measured; for comparisons, not a format voxrig reads).
std::uintmax_t vdb_mask_bytes(const Mask& mask);
/// What read_volume reads `path` as: "nrrd", "nifti", ..., "raw", "tiff", "tiff-stack" or "dicom".
std::string source_format(const std::filesystem::path& path, const ReadOptions& opt = {});
void write_volume(const std::filesystem::path& path, const AnyGrid& volume,
                  const WriteOptions& opt = {});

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

// Backends (used by read_volume/write_volume; exposed for tests).
AnyGrid read_itk(const std::filesystem::path& path, VolumeFormat f);
void write_itk(const std::filesystem::path& staged, const AnyGrid& v, VolumeFormat f, bool compress);
AnyGrid read_vdb(const std::filesystem::path& path);
void write_vdb(const std::filesystem::path& staged, const AnyGrid& v);
AnyGrid read_raw(const std::filesystem::path& path, const RawLayout& layout);
bool is_tiff_path(const std::filesystem::path& path);
AnyGrid read_tiff(const std::filesystem::path& path);
/// A .dcm or .dicom file name.
bool is_dicom_path(const std::filesystem::path& path);
/// One DICOM file read as a series of its own (a single slice, or a multi-frame image), through
/// the same walk and reader process as a folder's series.
AnyGrid read_dicom_file(const std::filesystem::path& file, const ReadOptions& opt);
/// A DICOM series or a folder of TIFF slices.
AnyGrid read_folder(const std::filesystem::path& dir, const ReadOptions& opt);

/// One DICOM series of a folder.
struct DicomSeries {
  std::string uid;          // SeriesInstanceUID
  std::string description;  // SeriesDescription (may be empty)
  std::size_t files = 0;
};
/// The series a folder holds (empty when it has no DICOM files). Throws IoError.
std::vector<DicomSeries> list_dicom_series(const std::filesystem::path& dir);
void write_raw(const std::filesystem::path& staged, const AnyGrid& v);

}  // namespace voxrig
