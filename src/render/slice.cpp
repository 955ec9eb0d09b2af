#include "voxrig/render/slice.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {

constexpr const char* kAxis = "xyz";

// The in-plane axes of a slice along `axis`: (u right, v down).
std::array<int, 2> plane_axes(int axis) {
  if (axis == 0) return {1, 2};
  if (axis == 1) return {0, 2};
  return {0, 1};
}

Index3 voxel(int axis, int index, int u, int v) {
  const auto [a, b] = plane_axes(axis);
  Index3 p{};
  p[std::size_t(axis)] = index;
  p[std::size_t(a)] = u;
  p[std::size_t(b)] = v;
  return p;
}

// The 1st and 99th percentiles of the volume's values (every 7th voxel at most a million).
std::array<double, 2> auto_window(const AnyGrid& volume) {
  std::vector<double> s;
  std::visit(
      [&](const auto& g) {
        const std::size_t n = g.size(), step = std::max<std::size_t>(1, n / 1000000);
        s.reserve(n / step + 1);
        for (std::size_t i = 0; i < n; i += step) {
          const double x = double(g.data()[i]);
          if (std::isfinite(x)) s.push_back(x);
        }
      },
      volume);
  if (s.empty()) return {0, 1};
  auto at = [&](double q) {
    const std::size_t k = std::min(s.size() - 1, std::size_t(q * double(s.size() - 1)));
    std::nth_element(s.begin(), s.begin() + std::ptrdiff_t(k), s.end());
    return s[k];
  };
  double lo = at(0.01), hi = at(0.99);
  if (!(hi > lo)) {
    const auto [mn, mx] = std::minmax_element(s.begin(), s.end());
    lo = *mn, hi = *mx;
  }
  if (!(hi > lo)) hi = lo + 1;
  return {lo, hi};
}

void draw_into(Image& img, int x0, int y0, int w, int h, const AnyGrid& volume, const Mask* object, int axis, int index,
               const std::array<double, 2>& win, const SliceOptions& opt) {
  const Geometry& g = geometry_of(volume);
  const auto [a, b] = plane_axes(axis);
  const int nu = g.dims[std::size_t(a)], nv = g.dims[std::size_t(b)];
  const double su = g.spacing[std::size_t(a)], sv = g.spacing[std::size_t(b)];
  // Pixels per mm, the same on both axes: the slice keeps its physical aspect.
  const double scale = std::min(double(w) / (nu * su), double(h) / (nv * sv));
  const int pw = std::max(1, int(nu * su * scale)), ph = std::max(1, int(nv * sv * scale));
  const int ox = x0 + (w - pw) / 2, oy = y0 + (h - ph) / 2;
  const double inv = 1.0 / (win[1] - win[0]);
  std::visit(
      [&](const auto& grid) {
        for (int py = 0; py < ph; ++py) {
          const int v = std::min(nv - 1, int((py + 0.5) / (sv * scale)));
          for (int px = 0; px < pw; ++px) {
            const int u = std::min(nu - 1, int((px + 0.5) / (su * scale)));
            const Index3 p = voxel(axis, index, u, v);
            const double x = double(grid(p[0], p[1], p[2]));
            const float c = std::isfinite(x) ? float(std::clamp((x - win[0]) * inv, 0.0, 1.0)) : 0.0f;
            Rgb col{c, c, c};
            if (object) {
              const auto on = [&](int uu, int vv) {
                if (uu < 0 || vv < 0 || uu >= nu || vv >= nv) return false;
                const Index3 q = voxel(axis, index, uu, vv);
                return (*object)(q[0], q[1], q[2]) != 0;
              };
              if (on(u, v) && (!on(u - 1, v) || !on(u + 1, v) || !on(u, v - 1) || !on(u, v + 1))) col = opt.outline;
            }
            img.set(ox + px, oy + py, col);
          }
        }
      },
      volume);
  if (opt.label) {
    char t[64];
    const Index3 c = voxel(axis, index, 0, 0);
    const double mm = g.index_to_world(Vec3(c[0], c[1], c[2]))[axis];
    std::snprintf(t, sizeof t, "%c=%d (%.1f mm)", kAxis[axis], index, mm);
    const int scale_text = h >= 300 ? 2 : 1;
    draw_text(img, x0 + 4, y0 + 4, t, Rgb{1.0f, 0.9f, 0.3f}, scale_text);
  }
}

void check_object(const AnyGrid& volume, const Mask* object) {
  if (object && object->geometry().dims != geometry_of(volume).dims)
    throw InvalidArgument("the object's outline is on a grid of other dimensions than the volume");
}

}  // namespace

void SliceOptions::validate() const {
  if (axis < 0 || axis > 2) throw InvalidArgument("a slice is along x, y or z");
  if (width < 16 || height < 16 || width > 8192 || height > 8192) throw InvalidArgument("a slice picture is 16..8192 pixels a side");
  if (window && !((*window)[1] > (*window)[0])) throw InvalidArgument("--window LO,HI needs HI > LO");
}

void parse_slice(const std::string& text, bool mm, const Geometry& grid, SliceOptions& opt) {
  const auto eq = text.find('=');
  if (eq != 1 || (text[0] != 'x' && text[0] != 'y' && text[0] != 'z'))
    throw InvalidArgument("'" + text + "': give the slice as x=N, y=N or z=N");
  const int axis = text[0] - 'x';
  char* end = nullptr;
  const std::string num = text.substr(2);
  const double v = std::strtod(num.c_str(), &end);
  if (num.empty() || *end != '\0' || !std::isfinite(v)) throw InvalidArgument("'" + text + "': " + num + " is not a number");
  double index = v;
  if (mm) {
    // Along the grid axis: where the world coordinate of that axis meets the voxel centres.
    const Vec3 o = grid.index_to_world(Vec3(0, 0, 0));
    Vec3 step = Vec3::Zero();
    step[axis] = 1;
    const Vec3 d = grid.index_to_world(step) - o;
    if (std::abs(d[axis]) < 1e-12) throw InvalidArgument("'" + text + "': the grid's " + text.substr(0, 1) + " axis does not move along world " + text.substr(0, 1));
    index = (v - o[axis]) / d[axis];
  } else if (v != std::floor(v)) {
    throw InvalidArgument("'" + text + "': a slice index is a whole number (world mm: --slice-mm)");
  }
  const int n = grid.dims[std::size_t(axis)];
  const long k = std::lround(index);
  if (k < 0 || k >= n)
    throw InvalidArgument("'" + text + "' is outside the grid: " + text.substr(0, 1) + " runs over slices 0.." + std::to_string(n - 1));
  opt.axis = axis;
  opt.index = int(k);
}

Image render_slice(const AnyGrid& volume, const Mask* object, const SliceOptions& opt) {
  opt.validate();
  check_object(volume, object);
  const Geometry& g = geometry_of(volume);
  const int n = g.dims[std::size_t(opt.axis)];
  const int index = opt.index < 0 ? n / 2 : opt.index;
  if (index >= n) throw InvalidArgument("slice " + std::to_string(index) + " is outside the grid (0.." + std::to_string(n - 1) + ")");
  Image img(opt.width, opt.height, Rgb{0.08f, 0.08f, 0.1f});
  draw_into(img, 0, 0, opt.width, opt.height, volume, object, opt.axis, index, opt.window ? *opt.window : auto_window(volume), opt);
  return img;
}

Image render_montage(const AnyGrid& volume, const Mask* object, int count, const SliceOptions& opt) {
  opt.validate();
  check_object(volume, object);
  const int n = geometry_of(volume).dims[std::size_t(opt.axis)];
  if (count < 1 || count > 400) throw InvalidArgument("--montage takes 1..400 slices");
  count = std::min(count, n);
  const int cols = int(std::ceil(std::sqrt(double(count) * opt.width / opt.height)));
  const int rows = (count + cols - 1) / cols;
  const int cw = opt.width / cols, ch = opt.height / rows;
  if (cw < 8 || ch < 8) throw InvalidArgument("the montage's cells would be under 8 pixels: give a larger --size or fewer slices");
  const auto win = opt.window ? *opt.window : auto_window(volume);
  Image img(opt.width, opt.height, Rgb{0.08f, 0.08f, 0.1f});
  SliceOptions cell = opt;
  cell.label = opt.label && cw >= 80;
  for (int i = 0; i < count; ++i) {
    // Evenly spaced, a step in from both ends: (i + 1) * n / (count + 1).
    const int index = std::clamp(int(std::lround(double(i + 1) * n / (count + 1) - 0.5)), 0, n - 1);
    draw_into(img, (i % cols) * cw, (i / cols) * ch, cw - 2, ch - 2, volume, object, opt.axis, index, win, cell);
  }
  return img;
}

}  // namespace voxrig
