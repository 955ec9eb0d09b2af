#include <gtest/gtest.h>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"

using namespace voxrig;

TEST(Generate, InsectLikeThePaper) {
  const Insect a = generate_insect();
  EXPECT_EQ(a.mask.dims(), (Index3{128, 128, 128}));
  const std::size_t n = count_nonzero(a.mask);
  EXPECT_GE(n, 50000u);
  EXPECT_LE(n, 56000u);
  ASSERT_EQ(a.legs.size(), 6u);
  EXPECT_EQ(a.legs.front().name, "front_left");
  for (const auto& leg : a.legs) {
    EXPECT_LT(leg.foot.z(), leg.hip.z());  // legs go down
    EXPECT_EQ(a.mask(int(leg.hip.x()), int(leg.hip.y()), int(leg.hip.z())), 1);
  }
  EXPECT_EQ(generate_insect().mask.values(), a.mask.values());  // deterministic
  // Left and right are mirror images in y.
  for (int k = 0; k < 128; k += 3)
    for (int j = 0; j < 128; j += 3)
      for (int i = 0; i < 128; i += 3) ASSERT_EQ(a.mask(i, j, k), a.mask(i, 127 - j, k));
}

TEST(Generate, TracheaLikeThePaper) {
  const Mask t = generate_trachea();
  EXPECT_EQ(t.dims(), (Index3{512, 512, 181}));
  const std::size_t n = count_nonzero(t);
  EXPECT_GE(n, 110000u);
  EXPECT_LE(n, 130000u);
  const auto box = bounding_box(t);
  ASSERT_TRUE(box);
  EXPECT_GE(box->hi[2] - box->lo[2], 160);
}

TEST(Generate, ByName) {
  EXPECT_EQ(generate("ellipsoid").dims(), (Index3{96, 64, 64}));
  EXPECT_THROW(generate("dragon"), InvalidArgument);
}
