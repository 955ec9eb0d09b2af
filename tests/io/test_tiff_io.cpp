// TIFF: multi-page files as z stacks, folders of 2-D slices in name order, and a cut page chain
// refused. The files are written here byte by byte (baseline TIFF: 8-bit grey, uncompressed, one
// strip a page), so the test does not read back what voxrig wrote.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/tiff_io.hpp"
#include "voxrig/io/volume_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

void put16(std::vector<std::uint8_t>& b, unsigned v) { b.push_back(std::uint8_t(v)), b.push_back(std::uint8_t(v >> 8)); }
void put32(std::vector<std::uint8_t>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(std::uint8_t(v >> (8 * i)));
}

// A little-endian baseline TIFF of `pages` pages of w x h bytes; page z holds value(x, y, z).
template <class F>
std::vector<std::uint8_t> tiff(int w, int h, int pages, F value) {
  std::vector<std::uint8_t> b = {'I', 'I', 42, 0};
  put32(b, 8);  // the first directory
  for (int z = 0; z < pages; ++z) {
    const std::uint32_t ifd = std::uint32_t(b.size());
    const std::uint32_t data = ifd + 2 + 10 * 12 + 4;
    struct Entry {
      unsigned tag, type;
      std::uint32_t value;
    };
    const Entry entries[] = {{256, 4, std::uint32_t(w)}, {257, 4, std::uint32_t(h)}, {258, 3, 8},  {259, 3, 1},
                             {262, 3, 1},               {273, 4, data},            {277, 3, 1},  {278, 4, std::uint32_t(h)},
                             {279, 4, std::uint32_t(w * h)}, {284, 3, 1}};
    put16(b, 10);
    for (const Entry& e : entries) {
      put16(b, e.tag), put16(b, e.type), put32(b, 1);
      if (e.type == 3) put16(b, e.value), put16(b, 0);
      else put32(b, e.value);
    }
    put32(b, z + 1 < pages ? data + std::uint32_t(w * h) : 0);  // the next directory follows the pixels
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) b.push_back(std::uint8_t(value(x, y, z)));
  }
  return b;
}

void write(const fs::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

int pattern(int x, int y, int z) { return 10 * z + 3 * y + x + 1; }

}  // namespace

TEST(TiffIo, MultiPageFileIsAZStack) {
  const fixtures::TempDir d("tiff");
  write(d / "stack.tif", tiff(4, 3, 5, pattern));
  const AnyGrid v = read_volume(d / "stack.tif");
  ASSERT_EQ(type_of(v), VoxelType::u8);
  const auto& g = std::get<Grid<std::uint8_t>>(v);
  EXPECT_EQ(g.geometry().dims, (Index3{4, 3, 5}));
  EXPECT_EQ(g.geometry().spacing, (std::array<double, 3>{1, 1, 1}));  // TIFF states none voxrig trusts
  for (int z = 0; z < 5; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) ASSERT_EQ(int(g(x, y, z)), pattern(x, y, z)) << x << " " << y << " " << z;
  EXPECT_EQ(source_format(d / "stack.tif"), "tiff");
}

TEST(TiffIo, FolderOfSlicesIsStackedInNameOrder) {
  const fixtures::TempDir d("tiff_folder");
  const fs::path dir = d / "slices";
  fs::create_directories(dir);
  // Written out of order: the names decide.
  for (int z : {2, 0, 1}) write(dir / ("slice_" + std::to_string(z) + ".tiff"), tiff(3, 2, 1, [z](int x, int y, int) { return pattern(x, y, z); }));
  const auto g = std::get<Grid<std::uint8_t>>(read_volume(dir));
  ASSERT_EQ(g.geometry().dims, (Index3{3, 2, 3}));
  for (int z = 0; z < 3; ++z) EXPECT_EQ(int(g(2, 1, z)), pattern(2, 1, z));
  // A slice of another size is refused, naming it.
  write(dir / "slice_3.tiff", tiff(4, 2, 1, pattern));
  try {
    (void)read_volume(dir);
    ADD_FAILURE() << "slices of different sizes were read";
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("slice_3.tiff"), std::string::npos) << e.what();
  }
}

TEST(TiffIo, ACutPageChainIsRefusedNotReadAsFewerSlices) {
  const fixtures::TempDir d("tiff_cut");
  std::vector<std::uint8_t> b = tiff(4, 3, 4, pattern);
  b.erase(b.end() - (12 + 40), b.end());  // into the last page's directory
  write(d / "cut.tif", b);
  try {
    (void)read_tiff(d / "cut.tif");
    ADD_FAILURE() << "a cut stack was read";
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("truncated TIFF"), std::string::npos) << e.what();
  }
}

TEST(TiffIo, NamesAreTiffByExtensionInAnyCase) {
  EXPECT_TRUE(is_tiff_path("a.tif"));
  EXPECT_TRUE(is_tiff_path("/x/B.TIFF"));
  EXPECT_FALSE(is_tiff_path("a.tif.gz"));
  EXPECT_FALSE(is_tiff_path("tif"));
}

// The bug (found by fuzzing): an entry with a count of a billion made ITK's libtiff allocate
// gigabytes in CanReadFile, before a byte of it was read. Every entry's values must now lie in the
// file, and a value type TIFF does not define is refused.
TEST(TiffIo, AnEntryClaimingGigabytesIsRefusedBeforeLibtiffAllocates) {
  const fixtures::TempDir d("tiff_count");
  auto refused = [&](std::vector<std::uint8_t> b, const std::string& want) {
    write(d / "bad.tif", b);
    try {
      (void)read_tiff(d / "bad.tif");
      ADD_FAILURE() << "read a TIFF whose entry says " << want;
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  };
  const std::vector<std::uint8_t> good = tiff(4, 3, 1, pattern);
  write(d / "good.tif", good);
  EXPECT_NO_THROW((void)read_tiff(d / "good.tif"));
  const std::size_t entry = 10 + 12 * 8;  // the first page's StripByteCounts (279, LONG)
  ASSERT_EQ(good[entry], 279 & 0xff);
  std::vector<std::uint8_t> huge = good;
  const std::uint8_t billion[4] = {0x00, 0xca, 0x9a, 0x3b};  // 1,000,000,000, little-endian
  std::copy(billion, billion + 4, huge.begin() + std::ptrdiff_t(entry + 4));
  refused(huge, "claims 4000000000 bytes past the end of the file");
  std::vector<std::uint8_t> odd = good;
  odd[entry + 2] = 0x65, odd[entry + 3] = 0x22;  // type 8805
  refused(odd, "unknown value type 8805");
}
