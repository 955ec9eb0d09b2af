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
#include "voxrig/io/tiff_io.hpp"
#include "backends.hpp"
#include "isolate.hpp"
#include "itk_util.hpp"

#include "slice_stack.hpp"

namespace fs = std::filesystem;

namespace voxrig::backend {

using detail::read_pixels;
using detail::slice_info;
using detail::SliceInfo;
using detail::stack;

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
      // Every value must lie in the file: libtiff sizes its buffers from the entry's count, and
      // a count of a billion made ITK's libtiff allocate gigabytes before it read a byte (found by
      // fuzzing). Types beyond TIFF 6.0's twelve (and IFD, 13) have no size to check: refused.
      static constexpr unsigned kTypeBytes[14] = {0, 1, 1, 2, 4, 8, 1, 1, 2, 4, 8, 4, 8, 4};
      if (type == 0 || type > 13)
        throw InvalidData("'" + path.string() + "': page " + std::to_string(page) + "'s tag " + std::to_string(tag) +
                          " has an unknown value type " + std::to_string(type));
      const std::uintmax_t bytes = std::uintmax_t(u32(entry + 4)) * kTypeBytes[type];
      if (bytes > 4 && std::uintmax_t(u32(entry + 8)) + bytes > size)
        throw InvalidData("'" + path.string() + "': truncated TIFF: page " + std::to_string(page) + "'s tag " +
                          std::to_string(tag) + " claims " + std::to_string(bytes) + " bytes past the end of the file");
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

}  // namespace voxrig::backend
