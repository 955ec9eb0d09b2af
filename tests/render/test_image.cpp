// Images: PNG encoding (read back with stb) and text drawn into pictures.
#include <gtest/gtest.h>

#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/render/image.hpp"
#include "voxrig/render/video.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

TEST(Image, PngAndText) {
  Image img(40, 20, {0, 0, 0});
  const int w = draw_text(img, 1, 1, "TP 2.0", {1, 1, 1}, 1);
  EXPECT_GT(w, 10);
  int lit = 0;
  for (auto b : img.rgb) lit += b > 0;
  EXPECT_GT(lit, 20);
  const auto png = encode_png(img);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png[1], 'P');
  EXPECT_EQ(png[2], 'N');
  EXPECT_EQ(png[3], 'G');
}

TEST(Image, PixelsSetGetAndBlendExactly) {
  Image img(4, 3, {0.0f, 0.0f, 0.0f});
  ASSERT_EQ(img.rgb.size(), 4u * 3u * 3u);
  img.set(2, 1, {1.0f, 0.5f, 0.0f});
  const std::size_t o = (1 * 4 + 2) * 3;  // row 1, column 2: rows from the top
  EXPECT_EQ(img.rgb[o], 255);
  EXPECT_EQ(img.rgb[o + 2], 0);
  EXPECT_NEAR(img.get(2, 1).r, 1.0f, 1e-6);
  img.blend(0, 0, {1.0f, 1.0f, 1.0f}, 0.5f);
  EXPECT_NEAR(img.rgb[0], 128, 1);
  img.blend(-1, 7, {1.0f, 1.0f, 1.0f}, 1.0f);  // outside: clipped, not written (set() is unchecked)
  int lit = 0;
  for (auto b : img.rgb) lit += b > 0;
  EXPECT_EQ(lit, 2 + 3);  // the set pixel's two channels and the blended one's three
}

TEST(Image, WrittenPngIsTheEncodedBytesAndTextWidthIsWhatIsDrawn) {
  Image img(64, 16);
  const int drawn = draw_text(img, 0, 0, "alpha 0.9", {1, 1, 1}, 1);
  EXPECT_EQ(drawn, text_width("alpha 0.9", 1));
  EXPECT_EQ(text_width("ab", 2), 2 * text_width("ab", 1));
  const fixtures::TempDir d("image");
  write_png(d / "a.png", img);
  std::ifstream f(d / "a.png", std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes, encode_png(img));
  EXPECT_THROW(write_png(d / "missing" / "a.png", img), IoError);
}

TEST(Image, SheetHoldsEveryPanelSideBySide) {
  const Image a(30, 20, {1, 0, 0}), b(30, 20, {0, 0, 1});
  const Image s = make_sheet({a, b}, {"red", "blue"}, "two panels");
  EXPECT_GE(s.width, 60);
  EXPECT_GT(s.height, 20);
  int red = 0, blue = 0;
  for (int y = 0; y < s.height; ++y)
    for (int x = 0; x < s.width; ++x) {
      const Rgb c = s.get(x, y);
      red += c.r > 0.99f && c.b < 0.01f;
      blue += c.b > 0.99f && c.r < 0.01f;
    }
  EXPECT_GE(red, 30 * 20 - 40);
  EXPECT_GE(blue, 30 * 20 - 40);
}
