#include "voxrig/io/volume_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <system_error>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "voxrig/io/itk_io.hpp"
#include "voxrig/io/raw_io.hpp"
#include "voxrig/io/tiff_io.hpp"
#include "voxrig/io/vdb_io.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}
std::optional<VolumeFormat> try_format(const fs::path& p) {
  const std::string n = lower(p.filename().string());
  if (n.ends_with(".nii.gz")) return VolumeFormat::nifti_gz;
  if (n.ends_with(".nii")) return VolumeFormat::nifti;
  if (n.ends_with(".nrrd")) return VolumeFormat::nrrd;
  if (n.ends_with(".nhdr")) return VolumeFormat::nhdr;
  if (n.ends_with(".mha")) return VolumeFormat::mha;
  if (n.ends_with(".mhd")) return VolumeFormat::mhd;
  if (n.ends_with(".vdb")) return VolumeFormat::vdb;
  if (n.ends_with(".raw")) return VolumeFormat::raw;
  return std::nullopt;
}
}  // namespace

VolumeFormat format_from_path(const fs::path& p) {
  if (auto f = try_format(p)) return *f;
  throw InvalidArgument("'" + p.string() +
                        "': unknown volume extension (use .nrrd, .nhdr, .mha, .mhd, .nii, "
                        ".nii.gz, .vdb or .raw)");
}

bool is_volume_path(const fs::path& p) { return try_format(p).has_value(); }

std::string_view to_string(VolumeFormat f) {
  switch (f) {
    case VolumeFormat::nrrd: return "nrrd";
    case VolumeFormat::nhdr: return "nhdr";
    case VolumeFormat::mha: return "mha";
    case VolumeFormat::mhd: return "mhd";
    case VolumeFormat::nifti: return "nifti";
    case VolumeFormat::nifti_gz: return "nifti-gz";
    case VolumeFormat::vdb: return "vdb";
    case VolumeFormat::raw: return "raw";
  }
  return "?";
}

AnyGrid read_volume(const fs::path& path, const ReadOptions& opt) {
  std::error_code ec;
  const bool folder = fs::is_directory(path, ec);
  const bool dicom_file = !opt.raw && !folder && is_dicom_path(path);
  if (!opt.raw && !folder && !dicom_file && !is_tiff_path(path)) format_from_path(path);  // unknown extension: usage error
  if (!fs::exists(path, ec)) throw IoError("'" + path.string() + "': no such file or folder");
  protect_input(path);
  AnyGrid g = [&]() -> AnyGrid {
   try {
    if (opt.raw) {  // --dims/--type given: raw samples whatever the extension
      if (folder) throw InvalidArgument("'" + path.string() + "': raw input must be a file");
      return read_raw(path, *opt.raw);
    }
    if (folder) return read_folder(path, opt);
    if (dicom_file) return read_dicom_file(path, opt);
    if (is_tiff_path(path)) return read_tiff(path);
    const VolumeFormat f = format_from_path(path);
    switch (f) {
      case VolumeFormat::vdb: return read_vdb(path);
      case VolumeFormat::raw:
        throw InvalidArgument("'" + path.string() + "': a .raw file needs --dims and --type");
      default: return read_itk(path, f);
    }
   } catch (const OverBudget& e) {
    const std::string what = e.what(), name = "'" + path.string() + "'";
    if (what.rfind(name, 0) == 0) throw;
    throw OverBudget(name + ": " + what);
   }
  }();
  if (opt.spacing && !opt.raw) {
    for (double v : *opt.spacing)
      if (!std::isfinite(v) || v <= 0) throw InvalidArgument("--spacing must be positive and finite");
    std::visit([&](auto& x) { x.geometry().spacing = *opt.spacing; }, g);
  }
  try {
    geometry_of(g).validate();
  } catch (const InvalidData& e) {
    throw InvalidData("'" + path.string() + "': " + e.what());
  }
  return g;
}

std::string source_format(const fs::path& path, const ReadOptions& opt) {
  std::error_code ec;
  if (opt.raw) return "raw";
  if (fs::is_directory(path, ec)) {
    bool any = false, all_tiff = true;
    for (const auto& e : fs::directory_iterator(path, ec)) {
      if (!e.is_regular_file(ec)) continue;
      any = true;
      all_tiff &= is_tiff_path(e.path());
    }
    return any && all_tiff ? "tiff-stack" : "dicom";
  }
  if (is_tiff_path(path)) return "tiff";
  if (is_dicom_path(path)) return "dicom";
  return std::string(to_string(format_from_path(path)));
}

void write_volume(const fs::path& path, const AnyGrid& v, const WriteOptions& opt) {
  const VolumeFormat f = format_from_path(path);
  geometry_of(v).validate();
  AtomicOutput out(path);
  switch (f) {
    case VolumeFormat::vdb: write_vdb(out.path(), v); break;
    case VolumeFormat::raw: write_raw(out.path(), v); break;
    default: write_itk(out.path(), v, f, opt.compress); break;
  }
  out.commit();
}

AnyGrid read_folder(const fs::path& dir, const ReadOptions& opt) {
  std::error_code ec;
  std::vector<fs::path> tiffs;
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    ++files;
    if (is_tiff_path(e.path())) tiffs.push_back(e.path());
  }
  if (ec) throw IoError("'" + dir.string() + "': cannot list the folder: " + ec.message());
  if (!tiffs.empty() && tiffs.size() == files) {
    std::sort(tiffs.begin(), tiffs.end());
    return read_tiff_folder(dir, tiffs);
  }
  return read_dicom_series(dir, opt);
}

}  // namespace voxrig
