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

TEST(MemoryBudget, AllocationOverTheBudgetIsRefusedBeforeItHappens) {
  const std::uint64_t before = memory_in_use();
  set_memory_budget(before + (std::uint64_t(1) << 20));  // 1 MiB more than is held now
  EXPECT_NO_THROW(Grid<std::uint8_t>(fixtures::dims(64, 64, 64)));  // 256 KiB
  try {
    Grid<float> g(fixtures::dims(128, 128, 128));  // 8 MiB
    FAIL() << "allocated over the budget";
  } catch (const OverBudget& e) {
    EXPECT_NE(std::string(e.what()).find("over the memory budget"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make_grid(VoxelType::f64, fixtures::dims(100, 100, 100)), OverBudget);
  set_memory_budget(0);
  EXPECT_EQ(memory_in_use(), before);  // what was refused was never counted
  EXPECT_GT(memory_budget(), std::uint64_t(1) << 28);
}

TEST(MemoryBudget, HeldStorageIsCountedAndReleased) {
  const std::uint64_t before = memory_in_use();
  {
    Grid<float> g(fixtures::dims(100, 100, 100));
    EXPECT_GE(memory_in_use() - before, std::uint64_t(4000000));
  }
  EXPECT_EQ(memory_in_use(), before);
}

TEST(MemoryBudget, SizesParseAndOverflowIsCaught) {
  EXPECT_EQ(parse_bytes("4096"), 4096u);
  EXPECT_EQ(parse_bytes("8G"), std::uint64_t(8) << 30);
  EXPECT_EQ(parse_bytes("512MiB"), std::uint64_t(512) << 20);
  EXPECT_EQ(parse_bytes("1.5k"), 1536u);
  EXPECT_THROW(parse_bytes("lots"), InvalidArgument);
  EXPECT_THROW(parse_bytes("-1G"), InvalidArgument);
  EXPECT_THROW(parse_bytes("3X"), InvalidArgument);
  EXPECT_THROW(grid_bytes(1 << 30, 1 << 30, 1 << 30, 1 << 30), InvalidData);
  EXPECT_EQ(grid_bytes(512, 512, 300, 2), std::uint64_t(512) * 512 * 300 * 2);
  EXPECT_EQ(format_bytes(std::uint64_t(3) << 30), "3.00 GiB");
}
