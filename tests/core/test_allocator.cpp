// Voxel storage: huge-page alignment of large blocks, no zero fill unless asked, the budget
// counted per block, and borrowed arrays that are never freed or counted.
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "voxrig/core/allocator.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"

using namespace voxrig;

TEST(VoxelAllocator, LargeBlocksAreHugePageAlignedSmallOnesCacheLineAligned) {
  VoxelVector<std::uint8_t> big(std::size_t(8) << 20), small(100);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(big.data()) % (std::uintptr_t(2) << 20), 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(small.data()) % 64, 0u);
}

TEST(VoxelAllocator, BlocksAreCountedWhileHeld) {
  const std::uint64_t before = memory_in_use();
  {
    VoxelVector<float> v(std::size_t(1) << 20);  // 4 MiB
    EXPECT_GE(memory_in_use(), before + (std::uint64_t(4) << 20));
    v.resize(std::size_t(1) << 10);
  }
  EXPECT_EQ(memory_in_use(), before);
}

TEST(VoxelAllocator, FillAndCopyAreExact) {
  VoxelVector<std::int16_t> v(1000, std::int16_t(-7));
  for (std::int16_t x : v) ASSERT_EQ(x, -7);
  VoxelVector<std::int16_t> w = v;
  EXPECT_TRUE(w == v);
  w[3] = 4;
  EXPECT_FALSE(w == v);
  EXPECT_EQ(v[3], -7);  // a copy is independent
}

TEST(VoxelAllocator, OverflowingSizesAreRefused) {
  VoxelAllocator<double> a;
  EXPECT_THROW((void)a.allocate(std::size_t(-1) / 4), OverBudget);
}

TEST(VoxelVector, BorrowedArraysAreReadInPlaceNotCountedAndCopiedOut) {
  std::vector<std::uint16_t> host(64, 5);
  const std::uint64_t before = memory_in_use();
  auto keeper = std::make_shared<int>(1);
  {
    VoxelVector<std::uint16_t> b = VoxelVector<std::uint16_t>::borrow(host.data(), host.size(), keeper);
    EXPECT_TRUE(b.borrowed());
    EXPECT_EQ(b.data(), host.data());
    EXPECT_EQ(memory_in_use(), before);
    EXPECT_EQ(keeper.use_count(), 2);  // held while the borrow lives
    b[0] = 9;
    EXPECT_EQ(host[0], 9);  // the caller's array itself
    const VoxelVector<std::uint16_t> copy = b;
    EXPECT_FALSE(copy.borrowed());
    EXPECT_NE(copy.data(), host.data());
    EXPECT_EQ(copy[0], 9);
  }
  EXPECT_EQ(keeper.use_count(), 1);
  EXPECT_EQ(memory_in_use(), before);
}
