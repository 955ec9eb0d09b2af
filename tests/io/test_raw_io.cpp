// Headerless samples: the layout must be given and match the file, byte order and a skipped
// header.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/io/raw_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;
using fixtures::expect_same_geometry;
using fixtures::odd_geometry;
using fixtures::ramp;
using fixtures::VolumeIo;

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

TEST_F(VolumeIo, RawHeaderBytesAreSkippedAndTheLayoutsGeometryKept) {
  const auto v = ramp<std::uint8_t>(fixtures::dims(3, 2, 2));
  {
    std::ofstream f(dir / "h.bin", std::ios::binary);
    f << "HEADER";
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size()));
  }
  RawLayout L;
  L.dims = {3, 2, 2};
  L.header_bytes = 6;
  L.spacing = {0.5, 1, 2};
  L.origin = {1, 2, 3};
  const auto r = std::get<Grid<std::uint8_t>>(read_raw(dir / "h.bin", L));
  EXPECT_EQ(r.values(), v.values());
  EXPECT_EQ(r.geometry().spacing, (std::array<double, 3>{0.5, 1, 2}));
  EXPECT_EQ(r.geometry().origin, (std::array<double, 3>{1, 2, 3}));
  write_raw(dir / "out.raw", AnyGrid(v));
  EXPECT_EQ(fs::file_size(dir / "out.raw"), v.size());
}
