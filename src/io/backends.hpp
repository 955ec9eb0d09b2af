#pragma once
// The tables the format backends hand back (core/plugin.hpp): one struct of function pointers a
// backend library, filled by the library's entry function with its own implementations, which
// live in namespace voxrig::backend. The public functions of io/*_io.hpp forward to them.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/grid.hpp"
#include "voxrig/core/plugin.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/io/vdb_io.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig::detail {

/// libvoxrig_itk_nrrd.so, libvoxrig_itk_meta.so, libvoxrig_itk_nifti.so, entry voxrig_itk_io: NRRD,
/// MetaImage and NIfTI, one each.
struct ItkTable {
  AnyGrid (*read)(const std::filesystem::path&, VolumeFormat);
  void (*write)(const std::filesystem::path&, const AnyGrid&, VolumeFormat, bool);
};

/// libvoxrig_series.so, entry voxrig_series_io: DICOM and TIFF.
struct SeriesTable {
  std::vector<DicomSeries> (*list_dicom_series)(const std::filesystem::path&);
  AnyGrid (*read_dicom_series)(const std::filesystem::path&, const ReadOptions&);
  AnyGrid (*read_dicom_file)(const std::filesystem::path&, const ReadOptions&);
  AnyGrid (*read_tiff)(const std::filesystem::path&);
  AnyGrid (*read_tiff_folder)(const std::filesystem::path&, const std::vector<std::filesystem::path>&);
};

/// libvoxrig_openvdb.so, entry voxrig_openvdb_io: OpenVDB files.
struct VdbTable {
  AnyGrid (*read)(const std::filesystem::path&);
  void (*write)(const std::filesystem::path&, const AnyGrid&);
  std::uintmax_t (*mask_bytes)(const Mask&);
  void (*write_grids)(const std::filesystem::path&, const std::vector<VdbGrid>&);
};

/// The ITK backend of format f: libvoxrig_itk_nrrd.so, _meta or _nifti.
inline const ItkTable& itk_backend(VolumeFormat f) {
  switch (f) {
    case VolumeFormat::nrrd:
    case VolumeFormat::nhdr: return backend_functions<ItkTable>("itk_nrrd", "itk_io");
    case VolumeFormat::mha:
    case VolumeFormat::mhd: return backend_functions<ItkTable>("itk_meta", "itk_io");
    case VolumeFormat::nifti:
    case VolumeFormat::nifti_gz: return backend_functions<ItkTable>("itk_nifti", "itk_io");
    default: break;
  }
  throw InvalidArgument("not a format of ITK's readers");
}
inline const SeriesTable& series_backend() { return backend_functions<SeriesTable>("series", "series_io"); }
inline const VdbTable& vdb_backend() { return backend_functions<VdbTable>("openvdb", "openvdb_io"); }

}  // namespace voxrig::detail

// The backends' implementations, each defined in its backend_*.cpp (the libraries named above);
// the same contracts as the public functions of io/*_io.hpp of the same names.
namespace voxrig::backend {
AnyGrid read_itk(const std::filesystem::path& path, VolumeFormat f);
void write_itk(const std::filesystem::path& staged, const AnyGrid& v, VolumeFormat f, bool compress);
std::vector<DicomSeries> list_dicom_series(const std::filesystem::path& dir);
AnyGrid read_dicom_series(const std::filesystem::path& dir, const ReadOptions& opt);
AnyGrid read_dicom_file(const std::filesystem::path& file, const ReadOptions& opt);
AnyGrid read_tiff(const std::filesystem::path& path);
AnyGrid read_tiff_folder(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& files);
AnyGrid read_vdb(const std::filesystem::path& path);
void write_vdb(const std::filesystem::path& staged, const AnyGrid& v);
std::uintmax_t vdb_mask_bytes(const Mask& mask);
void write_vdb_grids(const std::filesystem::path& path, const std::vector<VdbGrid>& grids);
}  // namespace voxrig::backend
