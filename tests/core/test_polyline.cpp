// Douglas-Peucker: the corner of an L stays, a straight or gently wiggling line keeps its ends.
#include <gtest/gtest.h>

#include "voxrig/core/polyline.hpp"

namespace voxrig {
namespace {

TEST(Polyline, KeepsTheCornerOfAnLAndOnlyTheEndsOfALine) {
  std::vector<Vec3> l;
  for (int i = 0; i <= 10; ++i) l.emplace_back(i, 0, 0);
  for (int j = 1; j <= 10; ++j) l.emplace_back(10, j, 0);
  const auto keep = douglas_peucker(l, 0.5);
  ASSERT_EQ(keep.size(), l.size());
  for (std::size_t i = 0; i < l.size(); ++i) EXPECT_EQ(bool(keep[i]), i == 0 || i == 10 || i + 1 == l.size()) << i;
  std::vector<Vec3> wiggle;
  for (int i = 0; i <= 20; ++i) wiggle.emplace_back(i, (i % 2) * 0.4, 0);
  const auto k2 = douglas_peucker(wiggle, 0.5);
  for (std::size_t i = 1; i + 1 < k2.size(); ++i) EXPECT_FALSE(k2[i]) << i;
  EXPECT_TRUE(k2.front() && k2.back());
  EXPECT_TRUE(douglas_peucker({}, 1.0).empty());
  EXPECT_EQ(douglas_peucker({Vec3(1, 2, 3)}, 1.0), std::vector<char>{1});
}

}  // namespace
}  // namespace voxrig
