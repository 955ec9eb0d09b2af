// Slices and montages: a grey section windowed to black..white, the object's outline over it,
// the physical aspect kept, the slice named by index or by world mm (checking grey values took
// NumPy and PIL before `render --slice`).
#include <gtest/gtest.h>

#include "voxrig/core/error.hpp"
#include "voxrig/render/slice.hpp"

using namespace voxrig;

namespace {
// 8 x 4 x 6 voxels, value = x (0..7), a 4x2 block of "object" at x 2..5, y 1..2 on every slice.
struct Scene {
  Grid<float> grey{Geometry{.dims = {8, 4, 6}}, 0.f};
  Mask object{Geometry{.dims = {8, 4, 6}}, 0};
  Scene() {
    for (int k = 0; k < 6; ++k)
      for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 8; ++i) {
          grey(i, j, k) = float(i);
          object(i, j, k) = i >= 2 && i <= 5 && j >= 1 && j <= 2;
        }
  }
};
}  // namespace

TEST(Slice, GreyValuesAreWindowedAndTheOutlineIsDrawn) {
  Scene s;
  SliceOptions o;
  o.axis = 2, o.index = 3, o.width = 80, o.height = 40, o.window = std::array<double, 2>{0, 7}, o.label = false;
  const Image img = render_slice(AnyGrid(s.grey), nullptr, o);
  // 8 x 4 voxels of 1 mm fill 80 x 40 pixels: 10 pixels a voxel. Voxel x = 0 is black, x = 7 white.
  EXPECT_EQ(img.get(5, 5).r, 0.0f);
  EXPECT_NEAR(img.get(75, 5).r, 1.0f, 1e-2);
  EXPECT_NEAR(img.get(35, 5).r, 3.0f / 7, 1e-2);
  const Image out = render_slice(AnyGrid(s.grey), &s.object, o);
  // Every object voxel of a 4x2 block touches the outside: all are outline; background is grey.
  EXPECT_NEAR(out.get(25, 15).g, o.outline.g, 1.0 / 255);  // 8-bit pixels
  EXPECT_NEAR(out.get(55, 25).b, o.outline.b, 1.0 / 255);
  EXPECT_NEAR(out.get(15, 5).r, 1.0f / 7, 1e-2);
}

TEST(Slice, AnisotropicVoxelsKeepTheirAspect) {
  Grid<std::uint8_t> g(Geometry{.dims = {10, 10, 3}, .spacing = {1.0, 2.0, 1.0}}, 200);
  SliceOptions o;
  o.width = o.height = 100;
  o.window = std::array<double, 2>{0, 255};
  o.label = false;
  const Image img = render_slice(AnyGrid(g), nullptr, o);
  // 10 mm x 20 mm: 50 x 100 pixels, centred; the margins keep the background.
  EXPECT_GT(img.get(50, 50).r, 0.7f);
  EXPECT_LT(img.get(10, 50).r, 0.2f);
  EXPECT_LT(img.get(90, 50).r, 0.2f);
}

TEST(Slice, NamedByIndexOrWorldMm) {
  const Geometry g{.dims = {8, 4, 6}, .spacing = {1, 1, 2.5}, .origin = {0, 0, -10}};
  SliceOptions o;
  parse_slice("z=4", false, g, o);
  EXPECT_EQ(o.axis, 2);
  EXPECT_EQ(o.index, 4);
  parse_slice("z=-4.9", true, g, o);  // (-4.9 + 10) / 2.5 = 2.04: slice 2
  EXPECT_EQ(o.index, 2);
  parse_slice("x=7", false, g, o);
  EXPECT_EQ(o.axis, 0);
  EXPECT_THROW(parse_slice("z=6", false, g, o), InvalidArgument);
  EXPECT_THROW(parse_slice("z=1.5", false, g, o), InvalidArgument);
  EXPECT_THROW(parse_slice("w=1", false, g, o), InvalidArgument);
  EXPECT_THROW(parse_slice("z=", false, g, o), InvalidArgument);
  EXPECT_THROW(parse_slice("z=40", true, g, o), InvalidArgument);
}

TEST(Slice, MontageShowsEvenlySpacedSlices) {
  Grid<float> g(Geometry{.dims = {16, 16, 9}}, 0.f);
  for (int k = 0; k < 9; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 16; ++i) g(i, j, k) = float(k);
  SliceOptions o;
  o.width = 300, o.height = 100, o.window = std::array<double, 2>{0, 8}, o.label = false;
  const Image img = render_montage(AnyGrid(g), nullptr, 3, o);
  // 3 cells side by side, slices 2, 4 and 6 (a step in from both ends): grey 2/8, 4/8, 6/8.
  EXPECT_NEAR(img.get(50, 50).r, 2.0f / 8, 1e-2);
  EXPECT_NEAR(img.get(150, 50).r, 4.0f / 8, 1e-2);
  EXPECT_NEAR(img.get(250, 50).r, 6.0f / 8, 1e-2);
  EXPECT_THROW(render_montage(AnyGrid(g), nullptr, 0, o), InvalidArgument);
}
