// NRRD, MetaImage and NIfTI through ITK: cut data, headers that promise more than the file holds,
// slice lists, and the backend itself.
#include <gtest/gtest.h>
#include <zlib.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/io/itk_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;
using fixtures::expect_same_geometry;
using fixtures::odd_geometry;
using fixtures::ramp;
using fixtures::VolumeIo;

TEST_F(VolumeIo, TruncatedPixelDataIsRejected) {
  const auto v = ramp<std::int16_t>(fixtures::dims(20, 20, 20));
  // {file written, file whose tail is cut}: detached formats lose the end of their data file.
  const std::pair<const char*, const char*> cases[] = {
      {"t.nrrd", "t.nrrd"}, {"t.mha", "t.mha"}, {"t.nii", "t.nii"}, {"d.nhdr", "d.raw"}, {"m.mhd", "m.raw"}};
  for (const auto& [name, cut] : cases) {
    SCOPED_TRACE(name);
    write_volume(dir / name, AnyGrid(v));
    ASSERT_TRUE(fs::exists(dir / cut));
    fs::resize_file(dir / cut, fs::file_size(dir / cut) - 3000);
    EXPECT_THROW(read_volume(dir / name), InvalidData);
  }
  write_volume(dir / "g.nii.gz", AnyGrid(v));
  fs::resize_file(dir / "g.nii.gz", fs::file_size(dir / "g.nii.gz") / 2);
  EXPECT_THROW(read_volume(dir / "g.nii.gz"), InvalidData);
}

TEST_F(VolumeIo, HeaderSizesThatDoNotMatchTheData) {
  const auto v = ramp<std::uint8_t>(fixtures::dims(10, 10, 10));
  write_volume(dir / "h.mhd", AnyGrid(v));
  // Claim more slices than the detached data holds.
  std::ifstream in(dir / "h.mhd");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = text.find("DimSize = 10 10 10");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 18, "DimSize = 10 10 40");
  std::ofstream(dir / "h.mhd") << text;
  EXPECT_THROW(read_volume(dir / "h.mhd"), InvalidData);
}

TEST_F(VolumeIo, HugeHeadersOverSmallDataAreRejected) {
  // Four gigabytes promised, six bytes given: a one-line error, no allocation of the promise.
  std::ofstream(dir / "huge.nrrd") << "NRRD0004\ntype: float\ndimension: 3\nsizes: 1000 1000 1000\nencoding: raw\n\nabcdef";
  std::ofstream(dir / "huge.nhdr") << "NRRD0004\ntype: float\ndimension: 3\nsizes: 1000 1000 1000\nencoding: raw\ndata file: huge.raw\n\n";
  std::ofstream(dir / "huge.raw") << "abcdef";
  for (const char* name : {"huge.nrrd", "huge.nhdr"}) {
    try {
      read_volume(dir / name);
      FAIL() << name;
    } catch (const InvalidData& e) {
      const std::string w = e.what();
      EXPECT_EQ(w.find('\n'), std::string::npos) << w;
      EXPECT_EQ(w.find("0x"), std::string::npos) << w;  // no ITK object addresses
    }
  }
}

// MetaImage slice lists: MetaIO hands the pattern to sprintf and divides by the step, which it
// computes as 0 for "PATTERN MIN MAX" over fewer numbers than slices (a crash found by fuzzing:
// SIGFPE). Good lists are read slice by slice; the others are refused before MetaIO sees them.
TEST_F(VolumeIo, MetaImageSliceListsReadAndBadOnesAreRefusedBeforeMetaIO) {
  for (int z = 1; z <= 6; ++z) {
    std::ofstream s(dir / ("s_" + std::string(z < 10 ? "00" : "0") + std::to_string(z) + ".raw"), std::ios::binary);
    for (int i = 0; i < 16; ++i) s.put(char(z));
  }
  auto header = [&](const std::string& name, const std::string& data_file) {
    std::ofstream h(dir / name);
    h << "ObjectType = Image\nNDims = 3\nDimSize = 4 4 6\nElementType = MET_UCHAR\nElementDataFile = " << data_file
      << "\n";
    return dir / name;
  };
  for (const std::string list : {"s_%03d.raw 1 6 1", "s_%03d.raw"}) {
    const AnyGrid v = read_volume(header("good.mhd", list));
    const auto& g = std::get<Grid<std::uint8_t>>(v);
    for (int k = 0; k < 6; ++k) EXPECT_EQ(g(1, 2, k), k + 1) << list;
  }
  const std::pair<std::string, std::string> bad[] = {
      {"s_%03d.raw 1 6", "its step is 0"},                 // MetaIO: (6 - 1) / 6 = 0, then a division by it
      {"s_%03d.raw 1 6 0", "its step is 0"},
      {"s_%s.raw 1 6 1", "only one %d"},                   // sprintf would read a string
      {"s_%d_%d.raw 1 6 1", "exactly one %d"},
      {"s_%03d.raw one 6 1", "not a slice number"},
      {"s_%03d.raw 6 1 1", "comes before its first"},
      {"s_%03d.raw 1 6 1 9", "PATTERN MIN MAX STEP"},
  };
  for (const auto& [list, want] : bad) {
    try {
      (void)read_volume(header("bad.mhd", list));
      ADD_FAILURE() << list << " was read";
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << list << ": " << e.what();
    }
  }
}

// A zlib stream of `bytes`; with `dictionary`, its header asks for a preset dictionary (FDICT,
// with the dictionary's Adler-32 and FCHECK made right) as zlib writes one after
// deflateSetDictionary.
std::string zlib_stream(const std::string& bytes, bool dictionary = false) {
  z_stream z{};
  deflateInit(&z, 6);
  if (dictionary) {
    const char dict[] = "voxrig";
    deflateSetDictionary(&z, reinterpret_cast<const Bytef*>(dict), sizeof dict - 1);
  }
  std::string out(deflateBound(&z, uLong(bytes.size())) + 16, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  z.avail_in = uInt(bytes.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// MetaIO inflates a compressed block until the stream ends or fails, and a zlib stream that asks
// for a preset dictionary does neither: inflate answers Z_NEED_DICT for ever (found by fuzzing:
// the read spun until libFuzzer's 10 s timeout). Such a block is refused before MetaIO sees it,
// in the header's own file, in a data file and in a slice file; plain zlib blocks still read.
TEST_F(VolumeIo, MetaImageZlibBlockAskingForAPresetDictionaryIsRefusedNotInflatedForEver) {
  const std::string voxels(64, char(7));
  auto local = [&](const std::string& name, const std::string& block, bool sized) {
    std::ofstream h(dir / name, std::ios::binary);
    h << "ObjectType = Image\nNDims = 3\nBinaryData = True\nCompressedData = True\n";
    if (sized) h << "CompressedDataSize = " << block.size() << "\n";
    h << "DimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n" << block;
    return dir / name;
  };
  const AnyGrid good = read_volume(local("good.mha", zlib_stream(voxels), true));
  EXPECT_EQ(std::get<Grid<std::uint8_t>>(good)(3, 2, 1), 7);
  auto refused = [&](const fs::path& file) {
    try {
      (void)read_volume(file);
      ADD_FAILURE() << file << " was read";
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find("preset zlib dictionary"), std::string::npos) << e.what();
    }
  };
  refused(local("dict.mha", zlib_stream(voxels, true), true));
  {  // a detached data file, and a slice list whose second slice asks for one
    std::ofstream(dir / "d.zraw", std::ios::binary) << zlib_stream(voxels, true);
    std::ofstream(dir / "d.mhd") << "ObjectType = Image\nNDims = 3\nBinaryData = True\nCompressedData = True\n"
                                    "DimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = d.zraw\n";
    refused(dir / "d.mhd");
  }
  for (int z = 1; z <= 4; ++z)
    std::ofstream(dir / ("c" + std::to_string(z) + ".zraw"), std::ios::binary)
        << zlib_stream(std::string(16, char(z)), false);
  const std::string list = "ObjectType = Image\nNDims = 3\nBinaryData = True\nCompressedData = True\n"
                           "DimSize = 4 4 4\nElementType = MET_UCHAR\nElementDataFile = c%d.zraw\n";
  std::ofstream(dir / "c.mhd") << list;
  const AnyGrid slices = read_volume(dir / "c.mhd");
  for (int k = 0; k < 4; ++k) EXPECT_EQ(std::get<Grid<std::uint8_t>>(slices)(2, 1, k), k + 1);
  std::ofstream(dir / "c2.zraw", std::ios::binary) << zlib_stream(std::string(16, char(2)), true);
  refused(dir / "c.mhd");
}

// MetaIO leaves the slices of a slice file it cannot open as zeros and goes on (it only prints
// "cannot open slice"), so a missing, short or unlisted slice read as a volume with black
// slices. Each named file must be there and hold its slice; LIST names them one per line.
TEST_F(VolumeIo, MetaImageSliceListWithAMissingOrShortSliceIsRefusedNotReadAsZeros) {
  for (int z = 1; z <= 3; ++z) {
    std::ofstream s(dir / ("l" + std::to_string(z) + ".raw"), std::ios::binary);
    s << std::string(16, char(10 * z));
  }
  auto header = [&](const std::string& data_file, const std::string& names = "") {
    std::ofstream(dir / "l.mhd") << "ObjectType = Image\nNDims = 3\nDimSize = 4 4 3\nElementType = MET_UCHAR\n"
                                    "ElementDataFile = "
                                 << data_file << "\n" << names;
    return dir / "l.mhd";
  };
  for (const auto& [data_file, names] : {std::pair<std::string, std::string>{"l%d.raw", ""},
                                         {"LIST", "l1.raw\nl2.raw\nl3.raw\n"}, {"LIST 2", "l1.raw\r\nl2.raw \nl3.raw\n"}}) {
    const AnyGrid v = read_volume(header(data_file, names));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(std::get<Grid<std::uint8_t>>(v)(3, 3, k), 10 * (k + 1)) << data_file;
  }
  const std::pair<std::pair<std::string, std::string>, std::string> bad[] = {
      {{"m%d.raw", ""}, "is missing"},
      {{"l%d.raw 2 4 1", ""}, "is missing"},                    // l4.raw
      {{"LIST", "l1.raw\nl2.raw\n"}, "names 2 files where its DimSize needs 3"},
      {{"LIST", "l1.raw\n\nl3.raw\n"}, "empty file name"},      // MetaIO indexes an empty name at -1
      {{"LIST", "l1.raw\nl2.raw\nnothing.raw\n"}, "is missing"},
      {{"LIST", "l1.raw\nl2.raw\nshort.raw\n"}, "pixel data truncated: 5 bytes where the header promises 16"},
      {{"LIST", "l1.raw\nl2.raw\n.\n"}, "a folder"},
  };
  std::ofstream(dir / "short.raw", std::ios::binary) << "12345";
  {  // a slice list without NDims (the scan read DimSize's axes before it was told how many: found by fuzzing)
    std::ofstream(dir / "n.mhd") << "ObjectType = Image\nDimSize = 4 4 3\nElementType = MET_UCHAR\nElementDataFile = LIST\nl1.raw\n";
    EXPECT_THROW((void)read_volume(dir / "n.mhd"), InvalidData);
  }
  for (const auto& [form, want] : bad) {
    try {
      (void)read_volume(header(form.first, form.second));
      ADD_FAILURE() << form.first << " was read";
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << form.first << ": " << e.what();
    }
  }
}

TEST_F(VolumeIo, ItkBackendRoundTripsEachFormatItself) {
  const Geometry g = odd_geometry();
  const auto v = ramp<float>(g);
  for (const auto& [name, f] : {std::pair{"b.nrrd", VolumeFormat::nrrd}, std::pair{"b.mha", VolumeFormat::mha},
                                std::pair{"b.nii.gz", VolumeFormat::nifti_gz}}) {
    SCOPED_TRACE(name);
    write_itk(dir / name, AnyGrid(v), f, true);
    const AnyGrid r = read_itk(dir / name, f);
    expect_same_geometry(geometry_of(r), g);
    EXPECT_EQ(std::get<Grid<float>>(r).values(), v.values());
  }
}
