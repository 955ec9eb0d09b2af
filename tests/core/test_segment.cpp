#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

using namespace voxrig;

TEST(Segment, Rules) {
  Grid<std::int16_t> g(fixtures::dims(5, 1, 1));
  g.values() = {-2, 0, 1, 2, 3};
  const AnyGrid a(g);
  EXPECT_EQ(segment(a).values(), (VoxelVector<std::uint8_t>{0, 0, 1, 1, 1}));
  EXPECT_EQ(segment(a, SegmentRule::threshold(2)).values(), (VoxelVector<std::uint8_t>{0, 0, 0, 1, 1}));
  EXPECT_EQ(segment(a, SegmentRule::label(1)).values(), (VoxelVector<std::uint8_t>{0, 0, 1, 0, 0}));
  EXPECT_EQ(segment(a, SegmentRule::threshold(-2)).values(), (VoxelVector<std::uint8_t>{1, 1, 1, 1, 1}));
  EXPECT_THROW(segment(a, SegmentRule::threshold(std::nan(""))), InvalidArgument);
}

TEST(Segment, CountAndBoundingBox) {
  Mask m(fixtures::dims(6, 5, 4));
  EXPECT_FALSE(bounding_box(m).has_value());
  m(1, 2, 3) = 1;
  m(4, 0, 1) = 1;
  EXPECT_EQ(count_nonzero(m), 2u);
  const auto b = bounding_box(m);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->lo, (Index3{1, 0, 1}));
  EXPECT_EQ(b->hi, (Index3{4, 2, 3}));
}
