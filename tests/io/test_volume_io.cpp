#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {
class VolumeIo : public ::testing::Test {
 protected:
  const fixtures::TempDir tmp{"io"};
  const fs::path& dir = tmp.path();
};

Geometry odd_geometry() {
  Geometry g = fixtures::dims(7, 5, 4);
  g.spacing = {0.5, 0.75, 2.5};
  g.origin = {-12.5, 3.25, 100};
  // A rotation about z by 90 degrees: axes stay orthonormal (NIfTI keeps those).
  g.direction = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  return g;
}

template <class T>
Grid<T> ramp(const Geometry& g) {
  Grid<T> v(g);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> d(0, 100);
  for (auto& x : v.values()) x = T(d(rng));
  return v;
}

void expect_same_geometry(const Geometry& a, const Geometry& b) {
  EXPECT_EQ(a.dims, b.dims);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.spacing[std::size_t(i)], b.spacing[std::size_t(i)], 1e-5);
    EXPECT_NEAR(a.origin[std::size_t(i)], b.origin[std::size_t(i)], 1e-4);
  }
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(a.direction[std::size_t(i)], b.direction[std::size_t(i)], 1e-5);
}

std::size_t entries(const fs::path& d) {
  return std::size_t(std::distance(fs::directory_iterator(d), fs::directory_iterator()));
}
}  // namespace

TEST_F(VolumeIo, RoundTripEveryFormatKeepsGeometryAndValues) {
  const Geometry g = odd_geometry();
  const auto v = ramp<std::int16_t>(g);
  for (const char* name : {"a.nrrd", "a.nhdr", "a.mha", "a.mhd", "a.nii", "a.nii.gz"}) {
    SCOPED_TRACE(name);
    write_volume(dir / name, AnyGrid(v));
    const AnyGrid r = read_volume(dir / name);
    EXPECT_EQ(type_of(r), VoxelType::i16);
    expect_same_geometry(geometry_of(r), g);
    EXPECT_EQ(std::get<Grid<std::int16_t>>(r).values(), v.values());
  }
  write_volume(dir / "c.nrrd", AnyGrid(v), {.compress = true});
  EXPECT_EQ(std::get<Grid<std::int16_t>>(read_volume(dir / "c.nrrd")).values(), v.values());
}

TEST_F(VolumeIo, RoundTripVoxelTypes) {
  const Geometry g = fixtures::dims(6, 4, 3);
  auto check = [&](auto grid) {
    using G = decltype(grid);
    write_volume(dir / "t.nrrd", AnyGrid(grid));
    const AnyGrid r = read_volume(dir / "t.nrrd");
    EXPECT_EQ(type_of(r), G::type);
    EXPECT_EQ(std::get<G>(r).values(), grid.values());
  };
  check(ramp<std::uint8_t>(g));
  check(ramp<std::int8_t>(g));
  check(ramp<std::uint16_t>(g));
  check(ramp<std::uint32_t>(g));
  check(ramp<std::int32_t>(g));
  check(ramp<float>(g));
  check(ramp<double>(g));
}

TEST_F(VolumeIo, VdbRoundTripKeepsGeometry) {
  Geometry g = odd_geometry();
  auto v = ramp<std::uint8_t>(g);
  v(0, 0, 0) = 0;  // background voxels at the corners must not shrink the grid
  v(6, 4, 3) = 0;
  write_volume(dir / "a.vdb", AnyGrid(v));
  const AnyGrid r = read_volume(dir / "a.vdb");
  EXPECT_EQ(type_of(r), VoxelType::f32);
  expect_same_geometry(geometry_of(r), g);
  const auto& f = std::get<Grid<float>>(r);
  for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(f.values()[i], float(v.values()[i]));
}

TEST_F(VolumeIo, RawNeedsItsLayoutAndExactSize) {
  const auto v = ramp<std::uint16_t>(fixtures::dims(5, 4, 3));
  write_volume(dir / "a.raw", AnyGrid(v));
  EXPECT_THROW(read_volume(dir / "a.raw"), InvalidArgument);
  RawLayout L;
  L.dims = {5, 4, 3};
  L.type = VoxelType::u16;
  EXPECT_EQ(std::get<Grid<std::uint16_t>>(read_volume(dir / "a.raw", {.raw = L})).values(), v.values());
  L.dims = {5, 4, 4};
  EXPECT_THROW(read_volume(dir / "a.raw", {.raw = L}), InvalidData);  // truncated
  L.dims = {5, 4, 2};
  EXPECT_THROW(read_volume(dir / "a.raw", {.raw = L}), InvalidData);  // sizes disagree
  L.dims = {5, 4, 3};
  L.big_endian = true;
  const auto be = std::get<Grid<std::uint16_t>>(read_volume(dir / "a.raw", {.raw = L}));
  EXPECT_EQ(be.values()[1], std::uint16_t((v.values()[1] >> 8) | (v.values()[1] << 8)));
}

TEST_F(VolumeIo, MissingAndUnknownFiles) {
  EXPECT_THROW(read_volume(dir / "none.nrrd"), IoError);
  EXPECT_THROW(read_volume(dir / "a.xyz"), InvalidArgument);
  EXPECT_THROW(write_volume(dir / "a.xyz", AnyGrid(Mask(fixtures::dims(2, 2, 2)))), InvalidArgument);
  // A folder is a DICOM series or a TIFF stack; one holding neither says so.
  const auto empty = dir / "no_images";
  std::filesystem::create_directories(empty);
  EXPECT_THROW(read_volume(empty), InvalidData);
}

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

TEST_F(VolumeIo, GarbageIsRejected) {
  for (const char* name : {"g.nrrd", "g.mha", "g.nii", "g.nii.gz", "g.vdb", "g.nhdr", "g.mhd"}) {
    SCOPED_TRACE(name);
    std::ofstream(dir / name) << "this is not a volume at all\n";
    EXPECT_THROW(read_volume(dir / name), InvalidData);
  }
}

TEST_F(VolumeIo, FailedWritesLeaveNothing) {
  const Mask m(fixtures::dims(4, 4, 4), 1);
  EXPECT_THROW(write_volume(dir / "missing-folder" / "a.nrrd", AnyGrid(m)), IoError);
  fs::create_directories(dir / "a.nrrd");  // a folder in the way
  EXPECT_THROW(write_volume(dir / "a.nrrd", AnyGrid(m)), IoError);
  fs::remove(dir / "a.nrrd");
  EXPECT_EQ(entries(dir), 0u);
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
