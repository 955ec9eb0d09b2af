#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "io_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

using fixtures::entries;
using fixtures::expect_same_geometry;
using fixtures::odd_geometry;
using fixtures::ramp;
using fixtures::VolumeIo;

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

TEST_F(VolumeIo, MissingAndUnknownFiles) {
  EXPECT_THROW(read_volume(dir / "none.nrrd"), IoError);
  EXPECT_THROW(read_volume(dir / "a.xyz"), InvalidArgument);
  EXPECT_THROW(write_volume(dir / "a.xyz", AnyGrid(Mask(fixtures::dims(2, 2, 2)))), InvalidArgument);
  // A folder is a DICOM series or a TIFF stack; one holding neither says so.
  const auto empty = dir / "no_images";
  std::filesystem::create_directories(empty);
  EXPECT_THROW(read_volume(empty), InvalidData);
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

