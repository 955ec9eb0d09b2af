#include "voxrig/render/image.hpp"

#include <stb_easy_font.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {
std::uint8_t to8(float v) { return std::uint8_t(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }
}  // namespace

Image::Image(int w, int h, Rgb fill) : width(w), height(h), rgb(std::size_t(w) * std::size_t(h) * 3) {
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) set(x, y, fill);
}

void Image::set(int x, int y, Rgb c) {
  std::uint8_t* p = &rgb[(std::size_t(y) * std::size_t(width) + std::size_t(x)) * 3];
  p[0] = to8(c.r), p[1] = to8(c.g), p[2] = to8(c.b);
}

Rgb Image::get(int x, int y) const {
  const std::uint8_t* p = &rgb[(std::size_t(y) * std::size_t(width) + std::size_t(x)) * 3];
  return {p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f};
}

void Image::blend(int x, int y, Rgb c, float a) {
  if (x < 0 || y < 0 || x >= width || y >= height || a <= 0) return;
  const Rgb o = get(x, y);
  a = std::min(a, 1.0f);
  set(x, y, {o.r + (c.r - o.r) * a, o.g + (c.g - o.g) * a, o.b + (c.b - o.b) * a});
}

std::vector<std::uint8_t> encode_png(const Image& img) {
  std::vector<std::uint8_t> out;
  auto sink = [](void* ctx, void* data, int size) {
    auto* v = static_cast<std::vector<std::uint8_t>*>(ctx);
    const auto* b = static_cast<const std::uint8_t*>(data);
    v->insert(v->end(), b, b + size);
  };
  if (img.width <= 0 || img.height <= 0) throw InvalidArgument("cannot encode an empty image");
  if (!stbi_write_png_to_func(sink, &out, img.width, img.height, 3, img.rgb.data(), img.width * 3))
    throw IoError("PNG encoding failed");
  return out;
}

void write_png(const std::filesystem::path& path, const Image& img) {
  const auto bytes = encode_png(img);
  AtomicOutput out(path);
  {
    std::ofstream f(out.path(), std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    f.flush();
    if (!f) throw IoError("cannot write '" + path.string() + "'");
  }
  out.commit();
}

int text_width(const std::string& text, int scale) {
  return stb_easy_font_width(const_cast<char*>(text.c_str())) * scale;
}

int draw_text(Image& img, int x, int y, const std::string& text, Rgb colour, int scale) {
  // stb_easy_font emits quads (4 vertices of 16 bytes: x, y, z, colour).
  static thread_local std::vector<char> buf(1 << 16);
  const int quads = stb_easy_font_print(0, 0, const_cast<char*>(text.c_str()), nullptr, buf.data(),
                                        int(buf.size()));
  for (int q = 0; q < quads; ++q) {
    const float* v = reinterpret_cast<const float*>(buf.data() + q * 64);
    const float x0 = v[0], y0 = v[1], x1 = v[8], y1 = v[9];  // vertices 0 and 2
    for (int py = int(y0 * scale); py < int(y1 * scale); ++py)
      for (int px = int(x0 * scale); px < int(x1 * scale); ++px) img.blend(x + px, y + py, colour, 1.0f);
  }
  return text_width(text, scale);
}

Image make_sheet(const std::vector<Image>& panels, const std::vector<std::string>& captions,
                 const std::string& title) {
  const int pad = 16, cap = 40, head = title.empty() ? 0 : 44;
  int w = pad, h = 0;
  for (const Image& p : panels) {
    w += p.width + pad;
    h = std::max(h, p.height);
  }
  Image sheet(w, head + pad + h + cap, {0.08f, 0.09f, 0.11f});
  const Rgb text{0.92f, 0.92f, 0.92f};
  if (!title.empty()) draw_text(sheet, pad, 14, title, text, 3);
  int x = pad;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const Image& p = panels[i];
    for (int yy = 0; yy < p.height; ++yy)
      for (int xx = 0; xx < p.width; ++xx) sheet.set(x + xx, head + pad + yy, p.get(xx, yy));
    if (i < captions.size()) {
      const int tw = text_width(captions[i], 2);
      draw_text(sheet, x + (p.width - tw) / 2, head + pad + h + 12, captions[i], text, 2);
    }
    x += p.width + pad;
  }
  return sheet;
}

}  // namespace voxrig
