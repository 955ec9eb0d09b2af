// The memory budget: allocations counted and refused before they happen, sizes parsed.
#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/grid.hpp"
#include "voxrig/core/memory.hpp"

using namespace voxrig;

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

TEST(MemoryBudget, CheckedProductsAndGridBytes) {
  EXPECT_EQ(checked_mul(1u << 20, 1u << 20, "a product"), std::uint64_t(1) << 40);
  EXPECT_THROW(checked_mul(std::uint64_t(1) << 40, std::uint64_t(1) << 40, "a product"), InvalidData);
  EXPECT_EQ(grid_bytes(10, 20, 30, 4), 24000u);
  EXPECT_THROW(grid_bytes(-1, 2, 3, 1), InvalidData);
  EXPECT_EQ(format_bytes(512), "512 B");
  EXPECT_EQ(format_bytes(std::uint64_t(3) << 29), "1.50 GiB");
  EXPECT_EQ(format_bytes(std::uint64_t(200) << 20), "200 MiB");
}
