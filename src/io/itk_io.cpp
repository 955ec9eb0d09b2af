// ITK backend: NRRD, MetaImage and NIfTI through itk::ImageIOBase, which reads any scalar voxel
// type without templating the whole pipeline.
#include <itkImageIOBase.h>
#include <itkImageIORegion.h>
#include <itkMetaImageIO.h>
#include <itkNiftiImageIO.h>
#include <itkNrrdImageIO.h>

#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"
#include "itk_util.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {

itk::ImageIOBase::Pointer make_io(VolumeFormat f) {
  switch (f) {
    case VolumeFormat::nrrd:
    case VolumeFormat::nhdr: return itk::NrrdImageIO::New().GetPointer();
    case VolumeFormat::mha:
    case VolumeFormat::mhd: return itk::MetaImageIO::New().GetPointer();
    case VolumeFormat::nifti:
    case VolumeFormat::nifti_gz: return itk::NiftiImageIO::New().GetPointer();
    default: break;
  }
  throw InvalidArgument("not an ITK format");
}

itk::IOComponentEnum to_itk(VoxelType t) {
  using C = itk::IOComponentEnum;
  switch (t) {
    case VoxelType::u8: return C::UCHAR;
    case VoxelType::i8: return C::CHAR;
    case VoxelType::u16: return C::USHORT;
    case VoxelType::i16: return C::SHORT;
    case VoxelType::u32: return C::UINT;
    case VoxelType::i32: return C::INT;
    case VoxelType::f32: return C::FLOAT;
    case VoxelType::f64: return C::DOUBLE;
  }
  return C::UNKNOWNCOMPONENTTYPE;
}

void* data_of(AnyGrid& g) {
  return std::visit([](auto& x) -> void* { return x.data(); }, g);
}
const void* data_of(const AnyGrid& g) {
  return std::visit([](const auto& x) -> const void* { return x.data(); }, g);
}


// ITK's MetaImage and NIfTI readers accept truncated pixel data silently (they zero-fill or print
// to stderr). Check the bytes that are there against what the header promises before reading.
std::uintmax_t file_size_or_zero(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

[[noreturn]] void truncated(const std::string& p, std::uintmax_t have, std::uintmax_t need) {
  throw InvalidData("'" + p + "': pixel data truncated: " + std::to_string(have) +
                    " bytes where the header promises " + std::to_string(need));
}

void check_meta(const fs::path& path, std::uintmax_t need) {
  std::ifstream f(path, std::ios::binary);
  std::string line, data_file = "LOCAL";
  bool compressed = false;
  long long header_size = 0, compressed_size = -1;
  std::uintmax_t header_end = 0;
  while (std::getline(f, line)) {
    header_end = std::uintmax_t(f.tellg());
    const auto eq = line.find('=');
    if (eq == std::string::npos) continue;
    std::string key = line.substr(0, eq), val = line.substr(eq + 1);
    auto trim = [](std::string& x) {
      x.erase(0, x.find_first_not_of(" \t\r"));
      x.erase(x.find_last_not_of(" \t\r") + 1);
    };
    trim(key), trim(val);
    if (key == "CompressedData") compressed = (val == "True" || val == "true");
    if (key == "HeaderSize") header_size = std::atoll(val.c_str());
    if (key == "CompressedDataSize") compressed_size = std::atoll(val.c_str());
    if (key == "ElementDataFile") {
      data_file = val;
      break;
    }
  }
  const std::string p = path.string();
  std::uintmax_t have;
  if (data_file == "LOCAL") {
    have = file_size_or_zero(path) - std::min(file_size_or_zero(path), header_end);
  } else if (data_file == "LIST" || data_file.find('%') != std::string::npos) {
    return;  // slice lists: ITK checks each file
  } else {
    const fs::path df = fs::path(data_file).is_absolute() ? fs::path(data_file) : path.parent_path() / data_file;
    std::error_code ec;
    if (!fs::exists(df, ec)) throw InvalidData("'" + p + "': its data file '" + data_file + "' is missing");
    have = file_size_or_zero(df);
    if (header_size > 0) have -= std::min<std::uintmax_t>(have, std::uintmax_t(header_size));
  }
  const std::uintmax_t want = compressed ? (compressed_size > 0 ? std::uintmax_t(compressed_size) : 1) : need;
  if (have < want) truncated(p, have, want);
}

// Raw-encoded NRRD: the bytes after the header (or in the detached data file) must hold the
// samples the header promises; checked before anything is allocated.
void check_nrrd(const fs::path& path, std::uintmax_t need) {
  std::ifstream f(path, std::ios::binary);
  std::string line, encoding = "raw", data_file;
  long long byte_skip = 0;
  std::uintmax_t header_end = 0;
  bool first = true;
  while (std::getline(f, line)) {
    header_end = std::uintmax_t(f.tellg());
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (first) {
      first = false;
      if (line.rfind("NRRD", 0) != 0) return;  // ITK will say what is wrong
      continue;
    }
    if (line.empty()) break;  // end of the header
    if (line[0] == '#') continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon), val = line.substr(colon + 1);
    while (!val.empty() && (val[0] == ' ' || val[0] == '=')) val.erase(0, 1);
    if (key == "encoding") encoding = val;
    if (key == "data file" || key == "datafile") data_file = val;
    if (key == "byte skip" || key == "byteskip") byte_skip = std::atoll(val.c_str());
  }
  if (encoding != "raw" || byte_skip < 0) return;  // compressed or text: teem checks those
  if (data_file.find(' ') != std::string::npos || data_file == "LIST") return;  // slice lists
  std::uintmax_t have;
  if (data_file.empty()) {
    have = file_size_or_zero(path) - std::min(file_size_or_zero(path), header_end);
  } else {
    const fs::path df = fs::path(data_file).is_absolute() ? fs::path(data_file) : path.parent_path() / data_file;
    std::error_code ec;
    if (!fs::exists(df, ec)) throw InvalidData("'" + path.string() + "': its data file '" + data_file + "' is missing");
    have = file_size_or_zero(df);
  }
  have -= std::min<std::uintmax_t>(have, std::uintmax_t(byte_skip));
  if (have < need) truncated(path.string(), have, need);
}

void check_nifti(const fs::path& path, bool gz, std::uintmax_t need) {
  const std::string p = path.string();
  gzFile g = gzopen(p.c_str(), "rb");
  if (!g) throw IoError("'" + p + "': cannot open for reading");
  unsigned char hdr[348];
  const int got = gzread(g, hdr, sizeof hdr);
  if (got != int(sizeof hdr)) {
    gzclose(g);
    throw InvalidData("'" + p + "': NIfTI header truncated");
  }
  std::int32_t sizeof_hdr;
  float vox_offset;
  std::memcpy(&sizeof_hdr, hdr, 4);
  std::memcpy(&vox_offset, hdr + 108, 4);
  if (sizeof_hdr != 348) {  // byte-swapped file
    auto swap4 = [](void* v) {
      auto* b = static_cast<unsigned char*>(v);
      std::swap(b[0], b[3]);
      std::swap(b[1], b[2]);
    };
    swap4(&vox_offset);
  }
  const std::uintmax_t offset = (std::isfinite(vox_offset) && vox_offset >= 348) ? std::uintmax_t(vox_offset) : 352;
  std::uintmax_t have = 348;
  if (gz) {
    static thread_local std::vector<char> buf(1 << 20);
    int n;
    while ((n = gzread(g, buf.data(), unsigned(buf.size()))) > 0) have += std::uintmax_t(n);
    int err = 0;
    gzerror(g, &err);
    gzclose(g);
    if (n < 0 || (err != Z_OK && err != Z_STREAM_END))
      throw InvalidData("'" + p + "': compressed data is corrupt or truncated");
  } else {
    gzclose(g);
    have = file_size_or_zero(path);
  }
  if (have < offset + need) truncated(p, have, offset + need);
}

// teem refuses a zero or negative spacing with "Error reading": say which field is wrong.
void nrrd_spacing_reason(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::string line;
  for (int n = 0; n < 64 && std::getline(f, line) && !line.empty() && line != "\r"; ++n) {
    if (line.rfind("spacings:", 0) != 0) continue;
    std::istringstream is(line.substr(9));
    std::string tok;
    while (is >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (tok != "nan" && tok != "NaN" && (!std::isfinite(v) || v <= 0))
        throw InvalidData("'" + path.string() + "': spacing " + tok + " is not a positive, finite length");
    }
  }
}

}  // namespace

AnyGrid read_itk(const fs::path& path, VolumeFormat f) {
  const std::string p = path.string();
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError("'" + p + "': cannot open for reading");
  }
  auto io = make_io(f);
  try {
    const QuietStderr quiet;
    if (!io->CanReadFile(p.c_str()))
      throw InvalidData("'" + p + "': not a valid " + std::string(to_string(f)) + " file");
    io->SetFileName(p);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    if (f == VolumeFormat::nrrd || f == VolumeFormat::nhdr) nrrd_spacing_reason(path);
    throw InvalidData("'" + p + "': unreadable header: " + itk_one_line(e.GetDescription()));
  }
  const unsigned nd = io->GetNumberOfDimensions();
  if (nd < 2) throw InvalidData("'" + p + "': needs 2 or 3 dimensions, has " + std::to_string(nd));
  for (unsigned a = 3; a < nd; ++a)
    if (io->GetDimensions(a) != 1)
      throw InvalidData("'" + p + "': has " + std::to_string(nd) +
                        " dimensions; only 3-D scalar volumes are supported");
  if (io->GetNumberOfComponents() != 1)
    throw InvalidData("'" + p + "': has " + std::to_string(io->GetNumberOfComponents()) +
                      " components per voxel; only scalar volumes are supported");
  const VoxelType t = itk_voxel_type(io->GetComponentType(), io->GetComponentSize(), p);
  Geometry g;
  for (unsigned a = 0; a < 3; ++a) {
    if (a < nd) {
      const auto n = io->GetDimensions(a);
      if (n == 0 || n > 1000000) throw InvalidData("'" + p + "': bad dimension " + std::to_string(n));
      g.dims[a] = int(n);
      g.spacing[a] = io->GetSpacing(a);
      g.origin[a] = io->GetOrigin(a);
      const auto dir = io->GetDirection(a);  // axis a in world coordinates
      for (unsigned r = 0; r < 3; ++r) g.direction[3 * r + a] = r < dir.size() ? dir[r] : (r == a);
    } else {
      g.dims[a] = 1;
      for (unsigned r = 0; r < 3; ++r) g.direction[3 * r + a] = (r == a);
    }
  }
  try {
    g.validate();
  } catch (const InvalidData& e) {
    throw InvalidData("'" + p + "': " + e.what());
  }
  const std::uintmax_t need = std::uintmax_t(g.voxel_count()) * voxel_size(t);
  if (f == VolumeFormat::mha || f == VolumeFormat::mhd) check_meta(path, need);
  if (f == VolumeFormat::nrrd || f == VolumeFormat::nhdr) check_nrrd(path, need);
  if (f == VolumeFormat::nifti || f == VolumeFormat::nifti_gz) check_nifti(path, f == VolumeFormat::nifti_gz, need);
  AnyGrid out = make_grid(t, g);
  itk_read_all(io, data_of(out), p, "pixel data truncated or unreadable");
  return out;
}

void write_itk(const fs::path& staged, const AnyGrid& v, VolumeFormat f, bool compress) {
  const std::string p = staged.string();
  const Geometry& g = geometry_of(v);
  auto io = make_io(f);
  io->SetNumberOfDimensions(3);
  itk::ImageIORegion region(3);
  for (unsigned a = 0; a < 3; ++a) {
    io->SetDimensions(a, unsigned(g.dims[a]));
    io->SetSpacing(a, g.spacing[a]);
    io->SetOrigin(a, g.origin[a]);
    std::vector<double> dir{g.direction[a], g.direction[3 + a], g.direction[6 + a]};
    io->SetDirection(a, dir);
    region.SetIndex(a, 0);
    region.SetSize(a, std::size_t(g.dims[a]));
  }
  io->SetIORegion(region);
  io->SetPixelType(itk::IOPixelEnum::SCALAR);
  io->SetComponentType(to_itk(type_of(v)));
  io->SetNumberOfComponents(1);
  io->SetUseCompression(compress || f == VolumeFormat::nifti_gz);
  io->SetFileName(p);
  try {
    io->WriteImageInformation();
    io->Write(data_of(v));
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot write '" + staged.filename().string() + "': " + itk_one_line(e.GetDescription()));
  }
}

}  // namespace voxrig
