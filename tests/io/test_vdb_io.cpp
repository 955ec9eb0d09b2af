// OpenVDB files: fog grids keeping the geometry, several grids in one file, and the size of a
// mask as OpenVDB stores it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "io_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/io/vdb_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;
using fixtures::expect_same_geometry;
using fixtures::odd_geometry;
using fixtures::ramp;
using fixtures::VolumeIo;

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

TEST_F(VolumeIo, SeveralGridsInOneFileAndDensityIsTheOneRead) {
  const Geometry g = odd_geometry();
  const auto grey = ramp<std::int16_t>(g);
  Mask object(g, 0);
  for (std::size_t i = 0; i < object.size(); i += 3) object.values()[i] = 1;
  const AnyGrid ga(grey), gm(object);
  write_vdb_grids(dir / "two.vdb", {{"values", &ga, &object}, {"density", &gm, nullptr}});
  const AnyGrid r = read_volume(dir / "two.vdb");
  expect_same_geometry(geometry_of(r), g);
  const auto& f = std::get<Grid<float>>(r);
  for (std::size_t i = 0; i < object.size(); ++i) ASSERT_EQ(f.values()[i], float(object.values()[i])) << i;
  // Grids on other grids do not share a file.
  Geometry h = g;
  h.spacing[0] = 2;
  const AnyGrid other(Mask(h, 1));
  EXPECT_THROW(write_vdb_grids(dir / "bad.vdb", {{"density", &gm, nullptr}, {"other", &other, nullptr}}), InvalidArgument);
  EXPECT_FALSE(fs::exists(dir / "bad.vdb"));
}

TEST_F(VolumeIo, MaskBytesArePositiveAndFarBelowTheRawSizeForASolidBlock) {
  Mask m(fixtures::dims(64, 64, 64), 0);
  for (int k = 8; k < 56; ++k)
    for (int j = 8; j < 56; ++j)
      for (int i = 8; i < 56; ++i) m(i, j, k) = 1;
  const auto bytes = vdb_mask_bytes(m);
  EXPECT_GT(bytes, 0u);
  EXPECT_LT(bytes, m.size() / 20);  // whole 8^3 leaves prune to tiles
}
