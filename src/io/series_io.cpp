// Folders of slices: DICOM series (GDCM through ITK) and TIFF stacks.
//
// DICOM: every file of the chosen series is read with GDCMImageIO (which applies the rescale
// slope and intercept, so CT comes out in Hounsfield units); slices are sorted by the position of
// their first voxel along the slice normal (not by file name), the z spacing is the distance
// between successive positions, and the origin and direction come from the first slice's
// ImagePositionPatient and ImageOrientationPatient (ITK's LPS world). A gap in the positions, a
// slice of another size or orientation, or a series with one slice are refused with the reason.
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
#include "voxrig/io/volume_io.hpp"
#include "isolate.hpp"
#include "itk_util.hpp"

namespace fs = std::filesystem;

namespace voxrig {

bool is_tiff_path(const fs::path& p) {
  std::string n = p.filename().string();
  for (auto& c : n) c = char(std::tolower(static_cast<unsigned char>(c)));
  return n.ends_with(".tif") || n.ends_with(".tiff");
}

namespace {

struct SliceInfo {
  std::string file;
  Index3 dims{1, 1, 1};
  std::array<double, 3> spacing{1, 1, 1}, origin{0, 0, 0};
  std::array<double, 9> direction{1, 0, 0, 0, 1, 0, 0, 0, 1};
  VoxelType type = VoxelType::u8;
  double along = 0;  // position along the slice normal, mm
};

// Information of one 2-D (or 3-D) file through an ITK ImageIO.
SliceInfo slice_info(itk::ImageIOBase* io, const std::string& file) {
  SliceInfo s;
  s.file = file;
  const QuietStderr quiet;
  try {
    if (!io->CanReadFile(file.c_str())) throw InvalidData("'" + file + "': not a readable image");
    io->SetFileName(file);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    throw InvalidData("'" + file + "': unreadable header: " + itk_one_line(e.GetDescription()));
  }
  const unsigned nd = io->GetNumberOfDimensions();
  if (io->GetNumberOfComponents() != 1)
    throw InvalidData("'" + file + "': has " + std::to_string(io->GetNumberOfComponents()) +
                      " components per voxel (RGB?); only scalar volumes are supported");
  for (unsigned a = 3; a < nd; ++a)
    if (io->GetDimensions(a) != 1)
      throw InvalidData("'" + file + "': has " + std::to_string(nd) + " dimensions; only 3-D scalar volumes are supported");
  s.type = itk_voxel_type(io->GetComponentType(), io->GetComponentSize(), file);
  for (unsigned a = 0; a < std::min(nd, 3u); ++a) {
    const auto n = io->GetDimensions(a);
    if (n == 0 || n > 1000000) throw InvalidData("'" + file + "': bad dimension " + std::to_string(n));
    s.dims[a] = int(n);
    s.spacing[a] = io->GetSpacing(a);
    s.origin[a] = io->GetOrigin(a);
    const auto dir = io->GetDirection(a);
    for (unsigned r = 0; r < 3; ++r) s.direction[3 * r + a] = r < dir.size() ? dir[r] : (r == a);
  }
  if (nd == 2) {  // the slice normal completes the frame
    const Vec3 u(s.direction[0], s.direction[3], s.direction[6]), v(s.direction[1], s.direction[4], s.direction[7]);
    const Vec3 w = u.cross(v);
    s.direction[2] = w.x(), s.direction[5] = w.y(), s.direction[8] = w.z();
  }
  return s;
}

void read_pixels(itk::ImageIOBase* io, const SliceInfo& s, void* dst) { itk_read_all(io, dst, s.file, "pixel data unreadable"); }

std::string fmt_mm(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

// Stacks equal-sized 2-D slices (already sorted) into one grid.
template <class Reader>
AnyGrid stack(const std::vector<SliceInfo>& slices, const Geometry& g, const Reader& read_one) {
  AnyGrid out = make_grid(slices.front().type, g);
  const std::size_t bytes = std::size_t(g.dims[0]) * std::size_t(g.dims[1]) * voxel_size(slices.front().type);
  char* base = std::visit([](auto& x) { return reinterpret_cast<char*>(x.data()); }, out);
  for (std::size_t k = 0; k < slices.size(); ++k) read_one(slices[k], base + k * bytes);
  return out;
}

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

void check_tiff_directories(const fs::path& path);

AnyGrid read_tiff_folder(const fs::path& dir, const std::vector<fs::path>& files) {
  auto io = itk::TIFFImageIO::New();
  std::vector<SliceInfo> slices;
  for (const auto& f : files) {
    check_tiff_directories(f);
    slices.push_back(slice_info(io, f.string()));
  }
  const SliceInfo& first = slices.front();
  for (const auto& s : slices) {
    if (s.dims != first.dims || s.dims[2] != 1)
      throw InvalidData("'" + dir.string() + "': TIFF slices of different sizes (" + std::to_string(first.dims[0]) + "x" +
                        std::to_string(first.dims[1]) + " and " + std::to_string(s.dims[0]) + "x" +
                        std::to_string(s.dims[1]) + "x" + std::to_string(s.dims[2]) + " in '" +
                        fs::path(s.file).filename().string() + "')");
    if (s.type != first.type) throw InvalidData("'" + dir.string() + "': TIFF slices of different voxel types");
  }
  Geometry g;  // TIFF has no geometry medical users trust: 1 mm unless --spacing
  g.dims = {first.dims[0], first.dims[1], int(slices.size())};
  return stack(slices, g, [&](const SliceInfo& s, void* dst) {
    slice_info(io, s.file);
    read_pixels(io, s, dst);
  });
}

}  // namespace

namespace {
// GDCM allocates (and zeroes) whatever length a data element claims before it reads the bytes,
// so a corrupt file claiming a 4 GB element takes seconds and gigabytes (found by fuzzing).
// Before GDCM sees a Part-10 file ("DICM" after the preamble), walk its elements and refuse one
// whose defined length runs past the end of the file. Sequences and items are walked into,
// undefined lengths (0xFFFFFFFF) are left to GDCM; big-endian and deflated syntaxes are not walked.
void check_dicom_lengths(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec || size == 0) return;
  // No element header fits in 1 to 7 bytes; GDCM asserts on such a file, with a meta group or
  // without (found by fuzzing).
  if (size < 8)
    throw InvalidData("'" + path.string() + "': " + std::to_string(size) +
                      " bytes, too few for an element header: not a slice (remove it from the folder)");
  bool big = false;  // the data set's byte order (a file meta group is always little endian)
  auto u16le = [](const unsigned char* b) { return unsigned(b[0] | (b[1] << 8)); };
  auto u16 = [&](const unsigned char* b) { return big ? unsigned((b[0] << 8) | b[1]) : u16le(b); };
  auto u32 = [&](const unsigned char* b) {
    return big ? (std::uint32_t(b[0]) << 24) | (std::uint32_t(b[1]) << 16) | (std::uint32_t(b[2]) << 8) | std::uint32_t(b[3])
               : std::uint32_t(b[0]) | (std::uint32_t(b[1]) << 8) | (std::uint32_t(b[2]) << 16) | (std::uint32_t(b[3]) << 24);
  };
  // A value representation DICOM defines (GDCM's VR::IsValid): two capital letters alone are not
  // one (found by fuzzing: a meta group whose first VR was "UB", which GDCM then read as implicit
  // and asserted on).
  auto has_vr = [](const unsigned char* b) {
    static const char* const vrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO",
                                      "LT", "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ",
                                      "SS", "ST", "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
    for (const char* v : vrs)
      if (b[0] == static_cast<unsigned char>(v[0]) && b[1] == static_cast<unsigned char>(v[1])) return true;
    return false;
  };
  // GDCM guesses a syntax from the first element with VR::GetVRType, which also takes "??" (its
  // name for an invalid VR) as a VR: explicit, then refused by the walk below (found by fuzzing).
  auto guess_vr = [&](const unsigned char* b) { return has_vr(b) || (b[0] == '?' && b[1] == '?'); };
  auto tag = [](unsigned group, unsigned element) {
    char t[16];
    std::snprintf(t, sizeof t, "%04x,%04x", group, element);
    return std::string(t);
  };
  std::uint64_t at = 0;
  bool implicit = false, meta = true;
  std::string syntax;
  {
    unsigned char head[132] = {};
    f.read(reinterpret_cast<char*>(head), 132);  // a file shorter than the preamble can still start a meta group
    f.clear();
    // A file meta group starts after the 128-byte preamble and "DICM", or, in files written
    // without the preamble, at byte 0. Either way it is explicit VR little endian by the
    // standard; GDCM asserts (abort()) on a preamble-less meta group it has to read as implicit
    // (found by fuzzing).
    if (size >= 132 && std::memcmp(head + 128, "DICM", 4) == 0) at = 132;
    // After "DICM" the file is DICOM to GDCM, whatever follows: too few bytes for an element
    // header are a cut file, not something GDCM passes over (it asserted, found by fuzzing).
    if (at == 132 && size - at < 8)
      throw InvalidData("'" + path.string() + "': truncated DICOM: " + std::to_string(size - at) +
                        " bytes after the DICM marker, too few for an element header");
    unsigned char e[20] = {};  // the first element (and the start of the second)
    f.seekg(std::streamoff(at));
    f.read(reinterpret_cast<char*>(e), sizeof e);
    f.clear();
    const unsigned group = u16le(e), element = u16le(e + 2);
    if (group != 0x0002) {
      // No meta group, after a preamble or without one: the data set's syntax, guessed the way
      // GDCM guesses it (FileMetaInformation::ReadCompat), so that the walk reads what GDCM will
      // read. GDCM asserted on, or allocated for, such files that it guessed as explicit big
      // endian (found by fuzzing).
      meta = false;
      if (group == 0x0008) {  // identifying group first: little endian
        implicit = !guess_vr(e + 4);
      } else if (group == 0x0800) {  // ACR-NEMA big endian
        big = true, implicit = !guess_vr(e + 4);
      } else if (element == 0x0010) {  // a private creator
        implicit = true;
      } else if (guess_vr(e + 4)) {
        big = group > 0xff || element > 0xff;
      } else if (group == 0 && element == 0 && u32(e + 4) == 4) {
        // GDCM reads past a (0000,0000) element, guesses again from the next one and asserts
        // that this guess is implicit little endian.
        implicit = true;
        const unsigned g2 = u16le(e + 12), e2 = u16le(e + 14);
        const bool implicit_le = at + 20 <= size && ((g2 == 0x0008 && !guess_vr(e + 16)) ||
                                                     (g2 != 0x0002 && g2 != 0x0008 && g2 != 0x0800 && e2 == 0x0010));
        if (!implicit_le)
          throw InvalidData("'" + path.string() + "': corrupt DICOM: a (0000,0000) element not followed by an implicit one");
      } else {
        return;  // not DICOM (a TIFF slice, a text file): GDCM gives up on it cleanly
      }
    }
  }
  bool fragments = false;  // inside encapsulated pixel data: items of bytes, then a delimiter
  int bits_allocated = -1;  // the last Bits Allocated seen, -1 before one
  while (at + 8 <= size) {
    unsigned char h[12];
    f.seekg(std::streamoff(at));
    if (!f.read(reinterpret_cast<char*>(h), 8)) return;
    const unsigned group = u16(h), element = u16(h + 2);
    if (meta && group != 2) {  // the meta group ended: the data set's syntax applies
      meta = false;
      while (!syntax.empty() && (syntax.back() == '\0' || syntax.back() == ' ')) syntax.pop_back();
      if (syntax == "1.2.840.10008.1.2.1.99") return;  // deflated: not walked
      // Without a transfer syntax (an empty meta group, or none) GDCM reads the data set as
      // explicit VR when its first element has a VR, else implicit.
      implicit = syntax.empty() ? !guess_vr(h + 4) : syntax == "1.2.840.10008.1.2";
      if (syntax == "1.2.840.10008.1.2.2") {  // explicit big endian: the tag was read in the meta's order
        big = true;
        continue;
      }
    }
    std::uint64_t len, header;
    if (fragments) {
      // Encapsulated pixel data: fragments (items of bytes) up to a sequence delimiter. GDCM
      // asserted on anything else there (found by fuzzing).
      if (group != 0xFFFE || (element != 0xE000 && element != 0xE0DD))
        throw InvalidData("'" + path.string() + "': corrupt DICOM: element (" + tag(group, element) +
                          ") inside encapsulated pixel data, where only fragments belong");
      len = u32(h + 4), header = 8;
      if (len == 0xFFFFFFFFu)
        throw InvalidData("'" + path.string() + "': corrupt DICOM: a pixel-data fragment of undefined length");
      if (element == 0xE0DD) fragments = false;
    } else if (group == 0xFFFE) {  // item and delimiters: tag + 4-byte length, no VR
      len = u32(h + 4), header = 8;
      if (element == 0xE000) len = 0;  // walk into the item
    } else if (implicit) {
      len = u32(h + 4), header = 8;
      if (group == 0x7FE0 && element == 0x0010 && len == 0xFFFFFFFFu) fragments = true, len = 0;
    } else {
      const char vr[3] = {char(h[4]), char(h[5]), 0};
      // GDCM asserts (abort()) on a VR it does not know (found by fuzzing).
      if (!has_vr(h + 4))
        throw InvalidData("'" + path.string() + "': corrupt DICOM: element (" + tag(group, element) +
                          ") has no valid value representation");
      // The file meta group holds no sequences; GDCM asserts on one there (found by fuzzing).
      if (meta && group == 2 && std::strcmp(vr, "SQ") == 0)
        throw InvalidData("'" + path.string() + "': corrupt DICOM: a sequence (" + tag(group, element) +
                          ") in the file meta group");
      // GDCM reads the image attributes through typed accessors that assert the element's VR is
      // the dictionary's (found by fuzzing: Rows stored as UI). Those it reads for a slice:
      struct Typed {
        unsigned group, element;
        const char* vr;
        const char* name;
      };
      static const Typed typed[] = {
          {0x0018, 0x0050, "DS", "Slice Thickness"},       {0x0018, 0x0088, "DS", "Spacing Between Slices"},
          {0x0020, 0x0013, "IS", "Instance Number"},       {0x0020, 0x0032, "DS", "Image Position (Patient)"},
          {0x0020, 0x0037, "DS", "Image Orientation (Patient)"}, {0x0028, 0x0002, "US", "Samples per Pixel"},
          {0x0028, 0x0004, "CS", "Photometric Interpretation"}, {0x0028, 0x0006, "US", "Planar Configuration"},
          {0x0028, 0x0008, "IS", "Number of Frames"},      {0x0028, 0x0010, "US", "Rows"},
          {0x0028, 0x0011, "US", "Columns"},               {0x0028, 0x0030, "DS", "Pixel Spacing"},
          {0x0028, 0x0034, "IS", "Pixel Aspect Ratio"},    {0x0028, 0x0100, "US", "Bits Allocated"},
          {0x0028, 0x0101, "US", "Bits Stored"},           {0x0028, 0x0102, "US", "High Bit"},
          {0x0028, 0x0103, "US", "Pixel Representation"},  {0x0028, 0x1050, "DS", "Window Center"},
          {0x0028, 0x1051, "DS", "Window Width"},          {0x0028, 0x1052, "DS", "Rescale Intercept"},
          {0x0028, 0x1053, "DS", "Rescale Slope"},         {0x0028, 0x1054, "LO", "Rescale Type"},
          {0x0054, 0x0081, "US", "Number of Slices"},
      };
      for (const Typed& t : typed)
        if (group == t.group && element == t.element && std::strcmp(vr, t.vr) != 0)
          throw InvalidData("'" + path.string() + "': corrupt DICOM: " + t.name + " (" + tag(group, element) +
                            ") is stored as " + vr + " where DICOM says " + t.vr);
      static const char* long_vrs[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"};
      bool long_form = false;
      for (const char* v : long_vrs) long_form |= std::strcmp(vr, v) == 0;
      if (long_form) {
        // A long-form header cut by the end of the file: GDCM asserts on it as on a cut short one.
        if (at + 12 > size || !f.read(reinterpret_cast<char*>(h + 8), 4))
          throw InvalidData("'" + path.string() + "': truncated DICOM: the header of element (" + tag(group, element) +
                            ") runs past the end of the file");
        len = u32(h + 8), header = 12;
        // Encapsulated pixel data holds fragments, not elements: walked as such.
        if (group == 0x7FE0 && element == 0x0010 && len == 0xFFFFFFFFu) fragments = true, len = 0;
        if (std::strcmp(vr, "SQ") == 0 || len == 0xFFFFFFFFu) len = 0;  // walk into sequences
      } else {
        len = u16(h + 6), header = 8;
      }
      // The transfer syntax, when the file holds it whole (a cut one is refused below: GDCM
      // asserted on a meta group that ended inside it, found by fuzzing).
      if (meta && group == 2 && element == 0x10 && len < 256 && at + header + len <= size) {
        syntax.resize(len);
        if (!f.read(syntax.data(), std::streamsize(len))) return;
      }
    }
    if (len == 0xFFFFFFFFu) len = 0;
    // The pixel format, read as GDCM reads it (US values), on which GDCM asserts otherwise (all
    // found by fuzzing): Samples per Pixel 1, 3 or 4 (all DICOM allows), Bits Stored <= Bits
    // Allocated (also: no pixel data without Bits Allocated, below), Pixel Representation 0 or 1.
    if (group == 0x0028 && (element == 0x0002 || element == 0x0100 || element == 0x0101 || element == 0x0103) &&
        len >= 2 && at + header + 2 <= size) {
      unsigned char v[2];
      f.seekg(std::streamoff(at + header));
      if (f.read(reinterpret_cast<char*>(v), 2)) {
        const unsigned value = u16(v);
        if (element == 0x0002 && value != 1 && value != 3 && value != 4)
          throw InvalidData("'" + path.string() + "': corrupt DICOM: Samples per Pixel (0028,0002) is " + std::to_string(value) +
                            "; DICOM allows 1, 3 or 4");
        if (element == 0x0100) bits_allocated = int(value);
        if (element == 0x0101 && bits_allocated >= 0 && int(value) > bits_allocated)
          throw InvalidData("'" + path.string() + "': corrupt DICOM: Bits Stored (0028,0101) is " + std::to_string(value) +
                            ", more than Bits Allocated (" + std::to_string(bits_allocated) + ")");
        if (element == 0x0103 && value > 1)
          throw InvalidData("'" + path.string() + "': corrupt DICOM: Pixel Representation (0028,0103) is " +
                            std::to_string(value) + "; DICOM allows 0 (unsigned) or 1 (signed)");
      }
    }
    if (group == 0x7FE0 && element == 0x0010 && !meta && bits_allocated < 0)
      throw InvalidData("'" + path.string() + "': corrupt DICOM: pixel data without Bits Allocated (0028,0100)");
    if (at + header + len > size)
      throw InvalidData("'" + path.string() + "': truncated or corrupt DICOM: element (" + tag(group, element) +
                        ") claims " + std::to_string(len) + " bytes, more than the file holds");
    at += header + len;
  }
  // A file that ends with its meta group: GDCM asserts reading past it (found by fuzzing).
  if (meta && at == size)
    throw InvalidData("'" + path.string() + "': truncated DICOM: the file ends after its file meta group, with no data set");
  // A piece of an element header at the end: GDCM asserts on the VR it cannot read (found by
  // fuzzing).
  if (at < size)
    throw InvalidData("'" + path.string() + "': truncated DICOM: " + std::to_string(size - at) +
                      " bytes after the last element, too few for an element header");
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

bool is_dicom_path(const fs::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".dcm" || ext == ".dicom";
}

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
    return read_folder(dir, opt);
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
  check_dicom_folder(dir);
  auto result = isolated_dicom(dir, [&](detail::ChildChannel& ch) { read_dicom_folder(dir, opt, ch); });
  detail::ResultReader in(result);
  return get_grid(in);
}

namespace {
// libtiff stops counting pages at a directory offset past the end of the file without a word,
// so a truncated stack would read as fewer slices: walk the directory chain ourselves.
void check_tiff_directories(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  unsigned char h[8];
  if (ec || !f.read(reinterpret_cast<char*>(h), 8)) return;  // ITK says what is wrong
  const bool le = h[0] == 'I' && h[1] == 'I', be = h[0] == 'M' && h[1] == 'M';
  if (!le && !be) return;
  auto u16 = [&](const unsigned char* b) { return le ? unsigned(b[0] | (b[1] << 8)) : unsigned((b[0] << 8) | b[1]); };
  auto u32 = [&](const unsigned char* b) {
    return le ? std::uint32_t(b[0]) | (std::uint32_t(b[1]) << 8) | (std::uint32_t(b[2]) << 16) | (std::uint32_t(b[3]) << 24)
              : (std::uint32_t(b[0]) << 24) | (std::uint32_t(b[1]) << 16) | (std::uint32_t(b[2]) << 8) | std::uint32_t(b[3]);
  };
  if (u16(h + 2) != 42) return;  // BigTIFF or not TIFF: left to libtiff
  std::uint32_t off = u32(h + 4);
  std::set<std::uint32_t> seen;
  std::map<unsigned, std::uint32_t> first_shape;
  for (int page = 1; off != 0; ++page) {
    if (!seen.insert(off).second) throw InvalidData("'" + path.string() + "': TIFF directories form a loop");
    unsigned char c[2];
    if (std::uintmax_t(off) + 2 > size || !f.seekg(off) || !f.read(reinterpret_cast<char*>(c), 2))
      throw InvalidData("'" + path.string() + "': truncated TIFF: page " + std::to_string(page) +
                        "'s directory lies past the end of the file");
    const std::uintmax_t next_at = std::uintmax_t(off) + 2 + 12 * std::uintmax_t(u16(c));
    // ITK 5.2's tag reader copies DateTime (tag 306) as the 20 bytes TIFF prescribes, whatever
    // the file holds: a shorter one is read past its end. And ITK sizes its row buffer from each
    // page but copies rows of the first page's size: every page must say the same width,
    // length, bits, samples and sample format (both found by fuzzing).
    std::map<unsigned, std::uint32_t> shape, counts;  // tag -> value and count, for the tags a page's size depends on
    for (unsigned e = 0; e < u16(c) && std::uintmax_t(off) + 2 + 12 * (e + 1) <= size; ++e) {
      unsigned char entry[12];
      if (!f.seekg(std::streamoff(std::uintmax_t(off) + 2 + 12 * e)) || !f.read(reinterpret_cast<char*>(entry), 12)) break;
      const unsigned tag = u16(entry), type = u16(entry + 2);
      // ITK copies ASCII tags with strlen: one that does not end in NUL is read past its end.
      if (type == 2 && u32(entry + 4) > 0) {
        const std::uint32_t n = u32(entry + 4);
        unsigned char last = 0;
        if (n <= 4) {
          last = entry[8 + n - 1];
        } else {
          const std::uintmax_t at = std::uintmax_t(u32(entry + 8)) + n - 1;
          char ch = 1;
          if (at >= size || !f.seekg(std::streamoff(at)) || !f.get(ch))
            throw InvalidData("'" + path.string() + "': truncated TIFF: page " + std::to_string(page) + "'s tag " +
                              std::to_string(tag) + " lies past the end of the file");
          last = static_cast<unsigned char>(ch);
        }
        if (last != 0)
          throw InvalidData("'" + path.string() + "': page " + std::to_string(page) + "'s text tag " + std::to_string(tag) +
                            " does not end in NUL");
      }
      if (tag == 306 && u32(entry + 4) != 20)
        throw InvalidData("'" + path.string() + "': page " + std::to_string(page) + "'s DateTime tag holds " +
                          std::to_string(u32(entry + 4)) + " characters where TIFF requires 20");
      if (tag == 256 || tag == 257 || tag == 258 || tag == 277 || tag == 339) {
        // One value each for one sample a voxel (what voxrig reads); BitsPerSample and
        // SampleFormat hold one per sample. More values make the field an offset that libtiff
        // and ITK read differently.
        counts[tag] = u32(entry + 4);
        shape[tag] = type == 3 ? u16(entry + 8) : u32(entry + 8);
      }
    }
    if (!shape.count(256) || !shape.count(257))
      throw InvalidData("'" + path.string() + "': page " + std::to_string(page) + " has no image width or length");
    const std::uint32_t spp = shape.count(277) ? shape[277] : 1;
    if (spp != 1 || (counts.count(258) && counts[258] != 1))
      throw InvalidData("'" + path.string() + "': has " + std::to_string(std::max<std::uint32_t>(spp, counts[258])) +
                        " components per voxel (RGB?); only scalar volumes are supported");
    for (const auto& [tag, n] : counts)
      if (n != 1)
        throw InvalidData("'" + path.string() + "': page " + std::to_string(page) + "'s tag " + std::to_string(tag) +
                          " holds " + std::to_string(n) + " values where one is expected");
    if (page == 1) first_shape = shape;
    else if (shape != first_shape)
      throw InvalidData("'" + path.string() + "': page " + std::to_string(page) +
                        " differs from page 1 in size, bits or samples (a stack's pages must agree)");
    unsigned char n[4];
    if (next_at + 4 > size || !f.seekg(std::streamoff(next_at)) || !f.read(reinterpret_cast<char*>(n), 4))
      throw InvalidData("'" + path.string() + "': truncated TIFF: page " + std::to_string(page) + "'s directory is cut");
    off = u32(n);
  }
}
}  // namespace

AnyGrid read_tiff(const fs::path& path) {
  check_tiff_directories(path);
  auto io = itk::TIFFImageIO::New();
  const SliceInfo s = slice_info(io, path.string());
  Geometry g;  // 1 mm unless --spacing
  g.dims = s.dims;
  AnyGrid out = make_grid(s.type, g);
  read_pixels(io, s, std::visit([](auto& x) -> void* { return x.data(); }, out));
  return out;
}

}  // namespace voxrig
