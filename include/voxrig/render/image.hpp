#pragma once
// 8-bit RGB images, PNG output through stb_image_write, text labels through stb_easy_font, and
// side-by-side sheets.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace voxrig {

struct Rgb {
  float r = 0, g = 0, b = 0;  // 0..1
};

struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width*height*3, row 0 at the top

  Image() = default;
  Image(int w, int h, Rgb fill = {});
  void set(int x, int y, Rgb c);
  Rgb get(int x, int y) const;
  /// Blends c over pixel (x, y) with opacity a (clipped to the image).
  void blend(int x, int y, Rgb c, float a);
};

/// PNG bytes of the image.
std::vector<std::uint8_t> encode_png(const Image& img);
/// Atomic PNG write. Throws IoError.
void write_png(const std::filesystem::path& path, const Image& img);

/// Draws text with its top-left corner at (x, y); `scale` pixels per font unit (the font is
/// ~7 units tall). Returns the text's width in pixels.
int draw_text(Image& img, int x, int y, const std::string& text, Rgb colour, int scale = 2);
int text_width(const std::string& text, int scale = 2);

/// Panels side by side with a caption under each, on a dark background.
Image make_sheet(const std::vector<Image>& panels, const std::vector<std::string>& captions,
                 const std::string& title);

}  // namespace voxrig
