#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/grid.hpp"
#include "voxrig/core/memory.hpp"

using namespace voxrig;

TEST(Grid, IndexIsXFastest) {
  Grid<int> g(fixtures::dims(3, 4, 5));
  EXPECT_EQ(g.index(1, 0, 0), 1u);
  EXPECT_EQ(g.index(0, 1, 0), 3u);
  EXPECT_EQ(g.index(0, 0, 1), 12u);
  g(2, 3, 4) = 7;
  EXPECT_EQ(g.values().back(), 7);
  EXPECT_EQ(g.at_or(-1, 0, 0, 9), 9);
}

TEST(Geometry, IndexToWorldRoundTrip) {
  Geometry g = fixtures::dims(10, 10, 10);
  g.spacing = {0.5, 2.0, 3.0};
  g.origin = {10, -5, 2};
  g.direction = {0, -1, 0, 1, 0, 0, 0, 0, 1};  // x axis points to +y, y axis to -x
  const Vec3 w = g.index_to_world(Vec3(1, 1, 1));
  EXPECT_NEAR(w.x(), 10 - 2.0, 1e-12);
  EXPECT_NEAR(w.y(), -5 + 0.5, 1e-12);
  EXPECT_NEAR(w.z(), 2 + 3.0, 1e-12);
  const Vec3 back = g.world_to_index(w);
  EXPECT_NEAR((back - Vec3(1, 1, 1)).norm(), 0, 1e-12);
  const Eigen::Matrix4d m = g.index_to_world_matrix();
  EXPECT_NEAR((m * Eigen::Vector4d(1, 1, 1, 1)).head<3>().x(), w.x(), 1e-12);
}

TEST(Geometry, ValidateRejectsBadGeometry) {
  Geometry g = fixtures::dims(2, 2, 2);
  EXPECT_NO_THROW(g.validate());
  g.spacing[1] = 0;
  EXPECT_THROW(g.validate(), InvalidData);
  g = fixtures::dims(0, 2, 2);
  EXPECT_THROW(g.validate(), InvalidData);
  g = fixtures::dims(2, 2, 2);
  g.direction = {1, 0, 0, 1, 0, 0, 0, 0, 1};
  EXPECT_THROW(g.validate(), InvalidData);
}

TEST(VoxelType, ParseAndConvert) {
  EXPECT_EQ(parse_voxel_type("int16"), VoxelType::i16);
  EXPECT_EQ(parse_voxel_type("float"), VoxelType::f32);
  EXPECT_THROW(parse_voxel_type("complex"), InvalidArgument);
  Grid<float> f(fixtures::dims(3, 1, 1));
  f.values() = {-3.6f, 2.5f, 300.0f};
  const auto u = convert<std::uint8_t>(AnyGrid(f));
  EXPECT_EQ(u.values()[0], 0);    // saturates
  EXPECT_EQ(u.values()[1], 2);    // rounds half to even
  EXPECT_EQ(u.values()[2], 255);  // saturates
  const auto r = value_range(AnyGrid(f));
  EXPECT_FLOAT_EQ(float(r[0]), -3.6f);
  EXPECT_FLOAT_EQ(float(r[1]), 300.0f);
}

