// NRRD, MetaImage and NIfTI through ITK: cut data, headers that promise more than the file holds,
// slice lists, and the backend itself.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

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
