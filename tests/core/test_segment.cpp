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

TEST(ComponentMap, LabelsEveryVoxelOfAPieceAlikeAndAgreesWithTheCount) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    Mask m(fixtures::dims(17, 13, 11), 0);
    std::bernoulli_distribution on(0.12);
    for (std::size_t i = 0; i < m.size(); ++i) m.data()[i] = on(rng);
    const ComponentMap cm(m);
    EXPECT_EQ(cm.count(), count_components(m));
    // Brute force: every pair of 26-adjacent object voxels shares a label; background has none.
    for (int k = 0; k < m.nz(); ++k)
      for (int j = 0; j < m.ny(); ++j)
        for (int i = 0; i < m.nx(); ++i) {
          const auto l = cm.label({i, j, k});
          EXPECT_EQ(l.has_value(), m(i, j, k) != 0);
          if (!l) continue;
          EXPECT_LT(*l, cm.count());
          for (int dz = 0; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int x = i + dx, y = j + dy, z = k + dz;
                if (x < 0 || y < 0 || x >= m.nx() || y >= m.ny() || z >= m.nz() || !m(x, y, z)) continue;
                EXPECT_EQ(*cm.label({x, y, z}), *l);
              }
        }
    EXPECT_FALSE(cm.label({-1, 0, 0}).has_value());
    EXPECT_FALSE(cm.label({0, 13, 0}).has_value());
  }
}
