#include <itkGDCMImageIO.h>
#include <itkGDCMSeriesFileNames.h>
#include <itkImageIOBase.h>
#include <itkImageIORegion.h>
#include <itkTIFFImageIO.h>

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <cstdio>
#include <sstream>

#include "voxrig/core/error.hpp"
#include "voxrig/io/dicom_io.hpp"
#include "backends.hpp"
#include "isolate.hpp"
#include "itk_util.hpp"

#include "dicom_lengths.hpp"
#include "slice_stack.hpp"

namespace fs = std::filesystem;

namespace voxrig::backend {

using detail::check_dicom_lengths;
using detail::fmt_mm;
using detail::read_pixels;
using detail::slice_info;
using detail::SliceInfo;
using detail::stack;

namespace {

// GDCM widens rescaled 16-bit data to 32 bits; CT in Hounsfield units fits 16 bits again.
AnyGrid narrow_to_int16(AnyGrid g) {
  if (type_of(g) == VoxelType::i32) {
    const auto r = value_range(g);
    if (r[0] >= -32768 && r[1] <= 32767) return convert<std::int16_t>(g);
  }
  return g;
}

// A series of one file: a multi-frame (enhanced) object or a single slice, read as it is.
// GDCM gives a multi-frame image without spatial positions (an angiogram, a cine) its Frame Time
// (ms between frames) as z spacing: Debian's 00191113.dcm read as 83 mm slices. Such a file is
// refused unless --spacing says what the frames are apart.
AnyGrid read_one_file_series(itk::GDCMImageIO* io, const std::string& file, bool spacing_given) {
  const SliceInfo s = slice_info(io, file);
  if (s.dims[2] > 1 && !spacing_given) {
    std::string frame_time, position;
    const bool has_time = io->GetValueFromTag("0018|1063", frame_time);
    const bool has_position = io->GetValueFromTag("0020|0032", position) || io->GetValueFromTag("0020|0037", position);
    const double ft = has_time ? std::atof(frame_time.c_str()) : 0;
    if (has_time && !has_position && std::abs(ft - s.spacing[2]) < 1e-6 * std::max(1.0, ft)) {
      char b[64];
      std::snprintf(b, sizeof b, "%g", ft);
      throw InvalidData("'" + file + "': a multi-frame image of " + std::to_string(s.dims[2]) +
                        " frames without spatial positions: GDCM gives its Frame Time (" + b +
                        " ms) as the z spacing, so the frames' spacing is unknown; give it with --spacing SX,SY,SZ");
    }
  }
  Geometry g;
  g.dims = s.dims;
  g.spacing = s.spacing;
  g.origin = s.origin;
  g.direction = s.direction;
  AnyGrid out = make_grid(s.type, g);
  read_pixels(io, s, std::visit([](auto& x) -> void* { return x.data(); }, out));
  return narrow_to_int16(std::move(out));
}

// GDCM fills a truncated uncompressed slice with zeros without a word: the file must hold the
// pixel bytes its header promises.
// The transfer syntax UID from a Part 10 file's meta group (explicit VR little endian), or "".
std::string transfer_syntax(const std::string& file) {
  std::ifstream f(file, std::ios::binary);
  char head[132];
  if (!f.read(head, 132) || std::string(head + 128, 4) != "DICM") return "";
  for (int n = 0; n < 64; ++n) {
    unsigned char e[8];
    if (!f.read(reinterpret_cast<char*>(e), 8)) return "";
    const int group = e[0] | (e[1] << 8), element = e[2] | (e[3] << 8);
    if (group != 0x0002) return "";
    const std::string vr(reinterpret_cast<char*>(e + 4), 2);
    std::uint32_t len = e[6] | (e[7] << 8);
    if (vr == "OB" || vr == "OW" || vr == "OF" || vr == "SQ" || vr == "UT" || vr == "UN") {
      unsigned char l[4];
      if (!f.read(reinterpret_cast<char*>(l), 4)) return "";
      len = std::uint32_t(l[0]) | (std::uint32_t(l[1]) << 8) | (std::uint32_t(l[2]) << 16) | (std::uint32_t(l[3]) << 24);
    }
    if (len > 4096) return "";
    std::string value(len, '\0');
    if (!f.read(value.data(), std::streamsize(len))) return "";
    if (element == 0x0010) {
      while (!value.empty() && (value.back() == '\0' || value.back() == ' ')) value.pop_back();
      return value;
    }
  }
  return "";
}

void check_dicom_pixels(itk::GDCMImageIO* io, const SliceInfo& s) {
  const std::string syntax = transfer_syntax(s.file);
  const bool implicit = syntax == "1.2.840.10008.1.2";
  const bool raw = implicit || syntax == "1.2.840.10008.1.2.1";
  if (!raw) return;  // compressed or big-endian: GDCM checks those streams itself
  std::ifstream f(s.file, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  // The last Pixel Data element (7FE0,0010) and the length it declares.
  const std::string tag("\xE0\x7F\x10\x00", 4);
  const auto at = bytes.rfind(tag);
  if (at == std::string::npos)
    throw InvalidData("'" + s.file + "': no pixel data element (the file is truncated)");
  std::size_t p = at + 4;
  std::uint64_t len = 0;
  auto u32 = [&](std::size_t o) {
    return std::uint64_t(std::uint8_t(bytes[o])) | (std::uint64_t(std::uint8_t(bytes[o + 1])) << 8) |
           (std::uint64_t(std::uint8_t(bytes[o + 2])) << 16) | (std::uint64_t(std::uint8_t(bytes[o + 3])) << 24);
  };
  if (implicit) {
    if (p + 4 > bytes.size()) throw InvalidData("'" + s.file + "': pixel data truncated");
    len = u32(p), p += 4;
  } else {
    if (p + 8 > bytes.size()) throw InvalidData("'" + s.file + "': pixel data truncated");
    len = u32(p + 4), p += 8;  // VR (OB/OW), two reserved bytes, 32-bit length
  }
  if (len == 0xFFFFFFFFu) return;  // undefined length: encapsulated
  // What the header promises: rows x columns x frames x BitsAllocated / 8 (when GDCM reports it).
  std::string bits;
  const long ba = io->GetValueFromTag("0028|0100", bits) ? std::atol(bits.c_str()) : 0;
  const std::uint64_t need = ba > 0 && ba <= 64 ? std::uint64_t(s.dims[0]) * std::uint64_t(s.dims[1]) *
                                                      std::uint64_t(s.dims[2]) * std::uint64_t(ba) / 8
                                                : 0;
  const std::uint64_t have = bytes.size() - p;
  if (have < len || len < need)
    throw InvalidData("'" + s.file + "': pixel data truncated: " + std::to_string(std::min<std::uint64_t>(have, len)) +
                      " bytes where " + std::to_string(std::max<std::uint64_t>(len, need)) + " are promised");
}

AnyGrid read_dicom(const fs::path& dir, const std::vector<std::string>& files, detail::ChildChannel& ch, bool spacing_given) {
  auto io = itk::GDCMImageIO::New();
  if (files.size() == 1) {
    ch.reading("reading it", files.front());
    check_dicom_pixels(io, slice_info(io, files.front()));
    return read_one_file_series(io, files.front(), spacing_given);
  }
  std::vector<SliceInfo> slices;
  slices.reserve(files.size());
  for (const auto& f : files) {
    ch.reading("reading its header", f);
    slices.push_back(slice_info(io, f));
    check_dicom_pixels(io, slices.back());
  }
  const SliceInfo& first = slices.front();
  const std::string d = dir.string();
  for (const auto& s : slices) {
    if (s.dims[0] != first.dims[0] || s.dims[1] != first.dims[1] || s.dims[2] != 1)
      throw InvalidData("'" + d + "': mixed slice sizes in one series (" + std::to_string(first.dims[0]) + "x" +
                        std::to_string(first.dims[1]) + " and " + std::to_string(s.dims[0]) + "x" +
                        std::to_string(s.dims[1]) + " in '" + fs::path(s.file).filename().string() + "')");
    if (s.type != first.type)
      throw InvalidData("'" + d + "': slices of different voxel types in one series");
    for (std::size_t i : {0, 3, 6, 1, 4, 7})  // the in-plane axes (columns 0 and 1)
      if (std::abs(s.direction[i] - first.direction[i]) > 1e-4)
        throw InvalidData("'" + d + "': slices of different orientations in one series");
  }
  const Vec3 normal(first.direction[2], first.direction[5], first.direction[8]);
  for (auto& s : slices) s.along = normal.dot(Vec3(s.origin[0], s.origin[1], s.origin[2]));
  std::stable_sort(slices.begin(), slices.end(), [](const SliceInfo& a, const SliceInfo& b) { return a.along < b.along; });
  Geometry g;
  g.dims = {first.dims[0], first.dims[1], int(slices.size())};
  g.spacing = {first.spacing[0], first.spacing[1], 1.0};
  g.origin = slices.front().origin;
  g.direction = first.direction;
  if (slices.size() >= 2) {
    // The spacing is the most common gap; a larger one is a missing slice.
    std::vector<double> gaps;
    for (std::size_t k = 1; k < slices.size(); ++k) gaps.push_back(slices[k].along - slices[k - 1].along);
    std::vector<double> sorted = gaps;
    std::sort(sorted.begin(), sorted.end());
    const double dz = sorted[sorted.size() / 2];
    if (!(dz > 1e-6))
      throw InvalidData("'" + d + "': two slices share the position " + fmt_mm(slices.front().along) +
                        " mm along the normal (duplicate slices?)");
    for (std::size_t k = 0; k < gaps.size(); ++k) {
      if (std::abs(gaps[k] - dz) <= 0.01 * dz + 1e-4) continue;
      if (gaps[k] > dz) {
        std::string missing;
        const int n = int(std::lround(gaps[k] / dz)) - 1;
        for (int m = 1; m <= std::min(n, 5); ++m)
          missing += (m > 1 ? ", " : "") + fmt_mm(slices[k].along + m * dz);
        if (n > 5) missing += ", ...";
        throw InvalidData("'" + d + "': " + std::to_string(std::max(n, 1)) + " slice(s) missing between " +
                          fmt_mm(slices[k].along) + " and " + fmt_mm(slices[k + 1].along) +
                          " mm along the normal (expected at " + missing + ")");
      }
      throw InvalidData("'" + d + "': uneven slice spacing (" + fmt_mm(gaps[k]) + " mm where the series has " +
                        fmt_mm(dz) + " mm)");
    }
    g.spacing[2] = dz;
  }
  AnyGrid out = stack(slices, g, [&](const SliceInfo& s, void* dst) {
    ch.reading("reading its pixels", s.file);
    slice_info(io, s.file);
    read_pixels(io, s, dst);
  });
  return narrow_to_int16(std::move(out));
}

}  // namespace

namespace {

// Our own checks of every file of a folder, in this process: they must never crash.
void check_dicom_folder(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) check_dicom_lengths(e.path());
}

constexpr const char* kScanning = "scanning the folder for DICOM series";

// GDCM's part: the series of a folder and their files. Runs in the reader process.
struct DicomScan {
  std::vector<DicomSeries> series;
  itk::GDCMSeriesFileNames::Pointer names;
};

DicomScan scan_dicom(const fs::path& dir, detail::ChildChannel& ch) {
  ch.reading(kScanning, dir.string());
  const QuietStderr quiet;  // GDCM reports every unreadable file on std::cerr, over many lines
  DicomScan scan;
  scan.names = itk::GDCMSeriesFileNames::New();
  scan.names->SetUseSeriesDetails(false);
  scan.names->SetGlobalWarningDisplay(false);
  try {
    scan.names->SetDirectory(dir.string());
    for (const auto& uid : scan.names->GetSeriesUIDs()) {
      DicomSeries s;
      s.uid = uid;
      s.files = scan.names->GetFileNames(uid).size();
      scan.series.push_back(s);
    }
  } catch (const itk::ExceptionObject& e) {
    throw IoError("'" + dir.string() + "': cannot scan for DICOM files: " + itk_one_line(e.GetDescription()));
  }
  // Descriptions from the first file of each series.
  for (auto& s : scan.series) {
    const std::string first = scan.names->GetFileNames(s.uid).front();
    ch.reading("reading its series description", first);
    auto io = itk::GDCMImageIO::New();
    try {
      io->SetFileName(first);
      io->ReadImageInformation();
      std::string v;
      if (io->GetValueFromTag("0008|103e", v)) {
        while (!v.empty() && (v.back() == ' ' || v.back() == '\0')) v.pop_back();
        s.description = v;
      }
    } catch (const itk::ExceptionObject&) {
    }
  }
  return scan;
}

void put_series(detail::ChildChannel& ch, const std::vector<DicomSeries>& series) {
  ch.put(std::uint64_t(series.size()));
  for (const auto& s : series) {
    ch.put_string(s.uid);
    ch.put(std::uint64_t(s.files));
    ch.put_string(s.description);
  }
}

std::vector<DicomSeries> get_series(detail::ResultReader& in) {
  std::vector<DicomSeries> out(in.get<std::uint64_t>());
  for (auto& s : out) {
    s.uid = in.get_string();
    s.files = std::size_t(in.get<std::uint64_t>());
    s.description = in.get_string();
  }
  return out;
}

void put_grid(detail::ChildChannel& ch, const AnyGrid& g) {
  const Geometry& geo = geometry_of(g);
  ch.put(std::uint32_t(type_of(g)));
  ch.put(geo);
  std::visit([&](const auto& x) { ch.write_large(x.data(), x.size() * sizeof(x.data()[0])); }, g);
}

AnyGrid get_grid(detail::ResultReader& in) {
  const auto type = VoxelType(in.get<std::uint32_t>());
  const auto geo = in.get<Geometry>();
  geo.validate();
  AnyGrid out = make_grid(type, geo);
  std::visit([&](auto& x) { in.read(x.data(), x.size() * sizeof(x.data()[0])); }, out);
  if (!in.done()) throw InvalidData("a reader process handed back a result of the wrong size");
  return out;
}

// When GDCM crashed scanning a folder: the file that makes it crash, found by scanning each
// file alone (in a folder of its own holding a link to it), thrown as that file's error; returns
// when no file crashes it alone (the caller then names the folder).
void trace_crash_to_file(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file(ec)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.size() > 4096) return;  // a folder that large is named as a whole
  std::string tmpl = (fs::temp_directory_path(ec) / "voxrig-dicom-XXXXXX").string();
  if (ec || !::mkdtemp(tmpl.data())) return;
  const fs::path one(tmpl);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code e;
      fs::remove_all(p, e);
    }
  } cleanup{one};
  for (const auto& f : files) {
    const fs::path link = one / f.filename();
    fs::create_symlink(fs::absolute(f, ec), link, ec);
    if (ec) return;
    try {
      (void)detail::run_isolated("GDCM", [&](detail::ChildChannel& ch) { (void)scan_dicom(one, ch); });
    } catch (const detail::ChildCrashed& c) {
      if (c.phase() == kScanning)
        throw detail::ChildCrashed("GDCM", c.signal(), c.exit_status(), "scanning it for DICOM series", f.string());
    } catch (const Cancelled&) {
      throw;
    } catch (const Error&) {
    }
    fs::remove(link, ec);
  }
}

// Runs GDCM's part of reading `dir` in a reader process; a crash while scanning is traced to
// the file that causes it.
template <class Work>
detail::ChildResult isolated_dicom(const fs::path& dir, const Work& work) {
  try {
    return detail::run_isolated("GDCM", work);
  } catch (const detail::ChildCrashed& e) {
    if (e.phase() == kScanning) trace_crash_to_file(dir);
    throw;
  }
}

}  // namespace

std::vector<DicomSeries> list_dicom_series(const fs::path& dir) {
  check_dicom_folder(dir);
  auto result = isolated_dicom(dir, [&](detail::ChildChannel& ch) { put_series(ch, scan_dicom(dir, ch).series); });
  detail::ResultReader in(result);
  return get_series(in);
}

namespace {
// Reads the chosen series of `dir`; runs in the reader process.
void read_dicom_folder(const fs::path& dir, const ReadOptions& opt, detail::ChildChannel& ch) {
  const DicomScan scan = scan_dicom(dir, ch);
  const auto& series = scan.series;
  if (series.empty())
    throw InvalidData("'" + dir.string() + "': no DICOM image and no TIFF slices in this folder");
  std::string uid = opt.series;
  if (uid.empty()) {
    if (series.size() > 1) {
      std::string list;
      for (const auto& s : series)
        list += " " + s.uid + " (" + std::to_string(s.files) + " files" + (s.description.empty() ? "" : ", " + s.description) + ")";
      throw InvalidArgument("'" + dir.string() + "' holds " + std::to_string(series.size()) +
                            " DICOM series; choose one with --series UID:" + list);
    }
    uid = series.front().uid;
  } else if (std::none_of(series.begin(), series.end(), [&](const DicomSeries& s) { return s.uid == uid; })) {
    throw InvalidArgument("'" + dir.string() + "': no DICOM series " + uid);
  }
  put_grid(ch, ch.keep(read_dicom(dir, scan.names->GetFileNames(uid), ch, opt.spacing.has_value())));  // kept: the parent copies it out
}
}  // namespace

AnyGrid read_dicom_file(const fs::path& file, const ReadOptions& opt) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw IoError("'" + file.string() + "': not a readable file");
  // A private folder holding a link to the file: the series machinery reads folders. Its name
  // is replaced by the file's in every message.
  // mkdtemp: a fresh folder only this user can enter, whose name another local user cannot
  // guess or plant in advance.
  std::string templ = (fs::temp_directory_path() / "voxrig-dcm-XXXXXX").string();
  if (!::mkdtemp(templ.data())) throw IoError("cannot make a temporary folder for '" + file.string() + "'");
  const fs::path dir = templ;
  struct Gone {
    fs::path d;
    ~Gone() {
      std::error_code e;
      fs::remove_all(d, e);
    }
  } gone{dir};
  fs::create_symlink(fs::absolute(file), dir / file.filename(), ec);
  if (ec) throw IoError("'" + file.string() + "': cannot link it for reading: " + ec.message());
  auto rename = [&](std::string m) {  // the link, then the folder, become the file's own name
    for (const std::string& from : {(dir / file.filename()).string(), dir.string()})
      for (std::size_t p; (p = m.find(from)) != std::string::npos;) m.replace(p, from.size(), file.string());
    return m;
  };
  try {
    return backend::read_dicom_series(dir, opt);
  } catch (const OverBudget& e) {
    throw OverBudget(rename(e.what()));
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(rename(e.what()));
  } catch (const InvalidData& e) {
    throw InvalidData(rename(e.what()));
  } catch (const IoError& e) {
    throw IoError(rename(e.what()));
  }
}

AnyGrid read_dicom_series(const fs::path& dir, const ReadOptions& opt) {
  check_dicom_folder(dir);
  auto result = isolated_dicom(dir, [&](detail::ChildChannel& ch) { read_dicom_folder(dir, opt, ch); });
  detail::ResultReader in(result);
  return get_grid(in);
}

}  // namespace voxrig::backend

// The backend's entry (core/plugin.hpp): the table io/dicom_io.cpp and io/tiff_io.cpp forward to.
extern "C" const void* voxrig_series_io() {
  static const voxrig::detail::SeriesTable table{&voxrig::backend::list_dicom_series, &voxrig::backend::read_dicom_series,
                                                 &voxrig::backend::read_dicom_file, &voxrig::backend::read_tiff,
                                                 &voxrig::backend::read_tiff_folder};
  return &table;
}
