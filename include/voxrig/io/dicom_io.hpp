#pragma once
// DICOM: series of a folder and single files (GDCM through ITK), read in a reader process so that
// a crash in GDCM is an error naming the file, not the end of the program.
//
// DICOM: every file of the chosen series is read with GDCMImageIO (which applies the rescale
// slope and intercept, so CT comes out in Hounsfield units); slices are sorted by the position of
// their first voxel along the slice normal (not by file name), the z spacing is the distance
// between successive positions, and the origin and direction come from the first slice's
// ImagePositionPatient and ImageOrientationPatient (ITK's LPS world). A gap in the positions, a
// slice of another size or orientation, or a series with one slice are refused with the reason.
// Before GDCM sees a Part-10 file its data elements are walked, and one whose length runs past
// the end of the file is refused (GDCM would allocate what it claims).
#include <filesystem>
#include <cstddef>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/io/volume_io.hpp"

namespace voxrig {

/// A .dcm or .dicom file name.
bool is_dicom_path(const std::filesystem::path& path);

/// One DICOM series of a folder.
struct DicomSeries {
  std::string uid;          // SeriesInstanceUID
  std::string description;  // SeriesDescription (may be empty)
  std::size_t files = 0;
};
/// The series a folder holds (empty when it has no DICOM files). Throws IoError.
std::vector<DicomSeries> list_dicom_series(const std::filesystem::path& dir);

/// The DICOM series of folder `dir` (opt.series picks one when it holds several; else
/// InvalidArgument listing them).
AnyGrid read_dicom_series(const std::filesystem::path& dir, const ReadOptions& opt);

/// One DICOM file read as a series of its own (a single slice, or a multi-frame image), through
/// the same walk and reader process as a folder's series.
AnyGrid read_dicom_file(const std::filesystem::path& file, const ReadOptions& opt);

}  // namespace voxrig
