#pragma once
// Helpers shared by the ITK-based readers (private to src/io).
#include <new>
#include <itkImageIOBase.h>
#include <itkImageIORegion.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "voxrig/core/error.hpp"
#include "voxrig/core/grid.hpp"

namespace voxrig {

// ITK's descriptions span lines and start "itk::ERROR: NrrdImageIO(0x55..): Method: ": keep
// the first meaningful line without the class and address.
inline std::string itk_one_line(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n' || c == '\r') {
      if (!out.empty()) break;
      continue;
    }
    out += c;
  }
  if (out.rfind("itk::ERROR: ", 0) == 0 || out.rfind("ITK ERROR: ", 0) == 0) {
    const auto close = out.find("): ");  // "ITK ERROR: TIFFImageIO(0x55..): message"
    if (close != std::string::npos) out = out.substr(close + 3);
  }
  while (!out.empty() && (out.back() == ':' || out.back() == ' ')) out.pop_back();
  return out.empty() ? std::string("ITK could not read it") : out;
}

inline VoxelType itk_voxel_type(itk::IOComponentEnum c, std::size_t bytes, const std::string& path) {
  using C = itk::IOComponentEnum;
  switch (c) {
    case C::UCHAR: return VoxelType::u8;
    case C::CHAR: return VoxelType::i8;
    case C::USHORT: return VoxelType::u16;
    case C::SHORT: return VoxelType::i16;
    case C::UINT: return VoxelType::u32;
    case C::INT: return VoxelType::i32;
    case C::ULONG:
      if (bytes == 4) return VoxelType::u32;
      break;
    case C::LONG:
      if (bytes == 4) return VoxelType::i32;
      break;
    case C::FLOAT: return VoxelType::f32;
    case C::DOUBLE: return VoxelType::f64;
    default: break;
  }
  throw InvalidData("'" + path + "': voxel type " + itk::ImageIOBase::GetComponentTypeAsString(c) +
                    " is not supported (use 8/16/32-bit integers or float)");
}

/// Sends stderr to /dev/null while it lives: ITK, GDCM and libtiff print multi-line warnings
/// with object addresses; voxrig reports failures as its own one-line errors instead.
class QuietStderr {
 public:
  QuietStderr() {
    // The fuzzers set VOXRIG_LIBRARY_STDERR=1: a sanitizer report inside a library must reach
    // their log.
    if (const char* e = std::getenv("VOXRIG_LIBRARY_STDERR"); e && *e == '1') return;
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, 2);
      ::close(null);
    }
  }
  ~QuietStderr() {
    if (saved_ < 0) return;
    std::fflush(stderr);
    ::dup2(saved_, 2);
    ::close(saved_);
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  int saved_ = -1;
};

/// Reads every pixel the ImageIO's header describes into dst; InvalidData naming `file` (and
/// `what` went wrong) on failure.
inline void itk_read_all(itk::ImageIOBase* io, void* dst, const std::string& file, const std::string& what) {
  const unsigned nd = io->GetNumberOfDimensions();
  itk::ImageIORegion region(nd);
  for (unsigned a = 0; a < nd; ++a) {
    region.SetIndex(a, 0);
    region.SetSize(a, io->GetDimensions(a));
  }
  io->SetIORegion(region);
  const QuietStderr quiet;
  try {
    io->Read(dst);
  } catch (const itk::ExceptionObject& e) {
    throw InvalidData("'" + file + "': " + what + ": " + itk_one_line(e.GetDescription()));
  } catch (const std::bad_alloc&) {
    // The voxels' own buffer is dst, allocated within the memory budget before this call: what the
    // reader failed to allocate is a buffer its header sized (MetaIO's compressed block, found by
    // fuzzing), so the file is at fault, not the machine.
    throw InvalidData("'" + file + "': " + what + ": the reader could not allocate a buffer the header sizes");
  }
}

}  // namespace voxrig
