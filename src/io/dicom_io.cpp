// DICOM: the file-name test here, the reading forwarded to the series backend (backend_dicom.cpp,
// libvoxrig_series.so: GDCM through ITK, in its reader process), loaded the first time a DICOM
// file or folder is read.
#include "voxrig/io/dicom_io.hpp"

#include <cctype>
#include <string>

#include "backends.hpp"

namespace fs = std::filesystem;

namespace voxrig {

bool is_dicom_path(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".dcm" || ext == ".dicom";
}

std::vector<DicomSeries> list_dicom_series(const fs::path& dir) { return detail::series_backend().list_dicom_series(dir); }

AnyGrid read_dicom_series(const fs::path& dir, const ReadOptions& opt) { return detail::series_backend().read_dicom_series(dir, opt); }

AnyGrid read_dicom_file(const fs::path& file, const ReadOptions& opt) { return detail::series_backend().read_dicom_file(file, opt); }

}  // namespace voxrig
