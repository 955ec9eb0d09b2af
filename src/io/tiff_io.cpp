// TIFF: the file-name test here, the reading forwarded to the series backend (backend_tiff.cpp,
// libvoxrig_series.so: ITK's libtiff reader), loaded the first time a TIFF file or stack is read.
#include "voxrig/io/tiff_io.hpp"

#include <cctype>
#include <string>

#include "backends.hpp"

namespace fs = std::filesystem;

namespace voxrig {

bool is_tiff_path(const fs::path& p) {
  std::string n = p.filename().string();
  for (auto& c : n) c = char(std::tolower(static_cast<unsigned char>(c)));
  return n.ends_with(".tif") || n.ends_with(".tiff");
}

AnyGrid read_tiff(const fs::path& path) { return detail::series_backend().read_tiff(path); }

AnyGrid read_tiff_folder(const fs::path& dir, const std::vector<fs::path>& files) {
  return detail::series_backend().read_tiff_folder(dir, files);
}

}  // namespace voxrig
