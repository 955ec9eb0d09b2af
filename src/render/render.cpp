#include "voxrig/render/render.hpp"
#include "voxrig/path/network.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "voxrig/core/error.hpp"
#include "voxrig/filter/filter.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "trilinear.hpp"

namespace voxrig {

void RenderOptions::validate() const {
  if (width < 1 || height < 1 || width > 16384 || height > 16384)
    throw InvalidArgument("image size " + std::to_string(width) + "x" + std::to_string(height) +
                          " is outside 1..16384");
  if (!std::isfinite(azimuth) || !std::isfinite(elevation))
    throw InvalidArgument("the view angles must be finite numbers");
  if (!(fov > 0 && fov < 170)) throw InvalidArgument("fov must be in (0, 170) degrees");
  if (!(scale >= 0) || !std::isfinite(scale)) throw InvalidArgument("scale must be >= 0");
  if (!std::isfinite(iso)) throw InvalidArgument("iso must be finite");
  if (!(step > 0 && step <= 2)) throw InvalidArgument("step must be in (0, 2] voxels");
  if (!(opacity > 0) || !std::isfinite(opacity)) throw InvalidArgument("opacity must be > 0");
  if (!(node_scale > 0 && node_scale <= 10)) throw InvalidArgument("node scale must be in (0, 10]");
  if (surface_opacity != -1 && !(surface_opacity >= 0 && surface_opacity <= 1))
    throw InvalidArgument("surface opacity must be in [0, 1]");
  if (window && (!std::isfinite((*window)[0]) || !std::isfinite((*window)[1]) ||
                 !((*window)[1] > (*window)[0])))
    throw InvalidArgument("window must be two finite numbers LO,HI with LO < HI");
}

Rgb colour_ramp(double t) {
  // Bright on dark backgrounds: blue, cyan, green, yellow, red.
  static const Rgb k[] = {{0.25f, 0.50f, 1.00f}, {0.10f, 0.85f, 0.95f}, {0.45f, 0.95f, 0.35f},
                          {1.00f, 0.85f, 0.15f}, {1.00f, 0.30f, 0.20f}};
  t = std::clamp(t, 0.0, 1.0) * 4.0;
  const int i = std::min(3, int(t));
  const float f = float(t - i);
  return {k[i].r + (k[i + 1].r - k[i].r) * f, k[i].g + (k[i + 1].g - k[i].g) * f,
          k[i].b + (k[i + 1].b - k[i].b) * f};
}

void Camera::ray(double px, double py, Vec3& o, Vec3& d) const {
  const double u = px - width / 2.0, v = py - height / 2.0;
  if (orthographic) {
    o = eye + (u / scale) * right - (v / scale) * up;
    d = forward;
  } else {
    o = eye;
    d = (forward + (u / focal) * right - (v / focal) * up).normalized();
  }
}

std::array<double, 3> Camera::project(const Vec3& w) const {
  if (orthographic) {
    const Vec3 rel = w - centre;
    const double x = width / 2.0 + rel.dot(right) * scale;
    const double y = height / 2.0 - rel.dot(up) * scale;
    return {x, y, (w - eye).dot(forward)};
  }
  const Vec3 rel = w - eye;
  const double z = rel.dot(forward);
  if (z <= 1e-9) return {std::nan(""), std::nan(""), -1};
  return {width / 2.0 + focal * rel.dot(right) / z, height / 2.0 - focal * rel.dot(up) / z, rel.norm()};
}

namespace {

constexpr int kB = 4;  // block edge, voxels

Rgb mix(Rgb a, Rgb b, float t) { return {a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t}; }
Rgb scaled(Rgb a, float s) { return {a.r * s, a.g * s, a.b * s}; }
Rgb add(Rgb a, Rgb b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
Rgb gamma(Rgb a) {
  auto g = [](float v) { return std::pow(std::clamp(v, 0.0f, 1.0f), 1.0f / 2.2f); };
  return {g(a.r), g(a.g), g(a.b)};
}

// Warm transfer function for CT-like data: brown -> orange -> ivory.
Rgb dvr_colour(float x) {
  static const Rgb k[] = {{0.55f, 0.12f, 0.08f}, {0.90f, 0.45f, 0.25f}, {0.98f, 0.82f, 0.60f}, {1.0f, 0.98f, 0.94f}};
  x = std::clamp(x, 0.0f, 1.0f) * 3.0f;
  const int i = std::min(2, int(x));
  return mix(k[i], k[i + 1], x - float(i));
}

}  // namespace

struct VolumeRenderer::Impl {
  Geometry geom;
  RenderMode mode;
  Grid<float> f;       // data as float
  Grid<float> smooth;  // shaded: smoothed for normals
  float iso = 0.5f, lo = 0, hi = 1;
  Index3 nb{};                 // blocks per axis
  std::vector<float> block_max;  // max over the block grown by one voxel
  Vec3 box_lo, box_hi;         // index-space box of the visible object (fit = object)
  Eigen::Matrix3d M, Minv;     // index -> world (linear part)
  Vec3 origin;

  float threshold() const {  // a sample below this is invisible
    return mode == RenderMode::shaded ? iso : lo + 0.02f * (hi - lo);
  }
  int block_of(double p, int axis) const {
    const int n = geom.dims[axis];
    int v = int(std::floor(p));
    v = std::clamp(v, 0, n - 1);
    return v / kB;
  }
  float block_value(int bx, int by, int bz) const {
    return block_max[std::size_t(bx) + std::size_t(nb[0]) * (std::size_t(by) + std::size_t(nb[1]) * bz)];
  }
};

VolumeRenderer::VolumeRenderer(const AnyGrid& volume, RenderMode mode, double iso,
                               std::optional<std::array<double, 2>> window)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.geom = geometry_of(volume);
  m.geom.validate();
  m.mode = mode;
  m.f = convert<float>(volume);
  m.iso = float(iso);
  const auto range = value_range(volume);
  m.lo = float(window ? (*window)[0] : range[0]);
  m.hi = float(window ? (*window)[1] : range[1]);
  if (!(m.hi > m.lo)) m.hi = m.lo + 1;
  const Eigen::Matrix4d A = m.geom.index_to_world_matrix();
  m.M = A.block<3, 3>(0, 0);
  m.Minv = m.M.inverse();
  m.origin = A.block<3, 1>(0, 3);
  if (mode == RenderMode::shaded) {
    Grid<float> bin(m.geom, 0.0f);
    for (std::size_t i = 0; i < bin.size(); ++i) bin.values()[i] = m.f.values()[i] >= m.iso ? 1.0f : 0.0f;
    m.smooth = gaussian_blur(bin, 1.2);
  }
  // Block maxima over each block grown by one voxel on every side.
  const Index3 n = m.geom.dims;
  for (int a = 0; a < 3; ++a) m.nb[a] = (n[a] + kB - 1) / kB;
  m.block_max.assign(std::size_t(m.nb[0]) * m.nb[1] * m.nb[2], -std::numeric_limits<float>::infinity());
  const float thr = m.threshold();
  Index3 blo{n[0], n[1], n[2]}, bhi{-1, -1, -1};
  for (int k = 0; k < n[2]; ++k)
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const float v = m.f(i, j, k);
        if (v >= thr) {
          blo = {std::min(blo[0], i), std::min(blo[1], j), std::min(blo[2], k)};
          bhi = {std::max(bhi[0], i), std::max(bhi[1], j), std::max(bhi[2], k)};
        }
        // The voxel belongs to its block and to the neighbouring blocks it borders.
        const int bi[2] = {i / kB, (i % kB == 0 && i > 0) ? i / kB - 1 : (i % kB == kB - 1 && i / kB + 1 < m.nb[0]) ? i / kB + 1 : i / kB};
        const int bj[2] = {j / kB, (j % kB == 0 && j > 0) ? j / kB - 1 : (j % kB == kB - 1 && j / kB + 1 < m.nb[1]) ? j / kB + 1 : j / kB};
        const int bk[2] = {k / kB, (k % kB == 0 && k > 0) ? k / kB - 1 : (k % kB == kB - 1 && k / kB + 1 < m.nb[2]) ? k / kB + 1 : k / kB};
        for (int c = 0; c < 2; ++c)
          for (int b = 0; b < 2; ++b)
            for (int a = 0; a < 2; ++a) {
              float& x = m.block_max[std::size_t(bi[a]) + std::size_t(m.nb[0]) * (std::size_t(bj[b]) + std::size_t(m.nb[1]) * bk[c])];
              x = std::max(x, v);
            }
      }
  if (bhi[0] < 0) blo = {0, 0, 0}, bhi = {n[0] - 1, n[1] - 1, n[2] - 1};
  m.box_lo = Vec3(blo[0], blo[1], blo[2]);
  m.box_hi = Vec3(bhi[0], bhi[1], bhi[2]);
}

VolumeRenderer::~VolumeRenderer() = default;
VolumeRenderer::VolumeRenderer(VolumeRenderer&&) noexcept = default;

Camera VolumeRenderer::camera(const RenderOptions& opt) const {
  const Impl& m = *impl_;
  opt.validate();
  Vec3 lo = m.box_lo, hi = m.box_hi;
  if (opt.fit == Fit::grid) {
    lo = Vec3::Zero();
    hi = Vec3(m.geom.dims[0] - 1, m.geom.dims[1] - 1, m.geom.dims[2] - 1);
  }
  if (opt.frame_box) lo = (*opt.frame_box)[0], hi = (*opt.frame_box)[1];
  Camera c;
  c.width = opt.width, c.height = opt.height;
  c.centre = m.origin + m.M * (0.5 * (lo + hi));
  // Radius of the fitted box (half its world diagonal, half a voxel beyond the centres).
  double R = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const Vec3 p((corner & 1 ? hi.x() + 0.5 : lo.x() - 0.5), (corner & 2 ? hi.y() + 0.5 : lo.y() - 0.5),
                 (corner & 4 ? hi.z() + 0.5 : lo.z() - 0.5));
    R = std::max(R, (m.origin + m.M * p - c.centre).norm());
  }
  const double az = opt.azimuth * std::numbers::pi / 180, el = opt.elevation * std::numbers::pi / 180;
  const Vec3 to_eye(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  c.forward = -to_eye;
  c.right = Vec3(-std::sin(az), std::cos(az), 0);
  c.up = c.right.cross(c.forward).normalized();
  c.orthographic = opt.projection == Projection::orthographic;
  const double half = std::min(opt.width, opt.height) / 2.0;
  if (c.orthographic) {
    c.scale = opt.scale > 0 ? opt.scale : 0.95 * half / R;
    c.eye = c.centre - c.forward * (2 * R + 1);
  } else {
    const double t = std::tan(opt.fov * std::numbers::pi / 360);
    c.focal = half / t;
    c.eye = c.centre - c.forward * (1.05 * R / std::sin(opt.fov * std::numbers::pi / 360));
  }
  return c;
}

namespace {

// What one ray returns: colour (straight for shaded and mip, premultiplied for dvr), coverage
// and depth (mm along the ray to the surface, +inf where none).
struct Sample {
  Rgb col{0, 0, 0};
  float a = 0;
  float depth = std::numeric_limits<float>::infinity();
};

// A ray in index space, clipped to the trilinear support [-1, n]; t is in index units.
struct Ray {
  Vec3 o, d;        // index-space origin and unit direction
  Vec3 dw;          // world direction (unit)
  double k = 1;     // index units per mm along the ray
  double t0 = 0, t1 = 0;
};

struct Lights {
  Vec3 key, fill;
};

// Everything a ray needs, shared by the three modes.
struct RayContext {
  const VolumeRenderer::Impl& m;
  const Camera& cam;
  const RenderOptions& opt;
  Lights light;
};

}  // namespace

// The ray marcher and the three render modes, each a function of its own.
struct RayCaster {
  const RayContext& c;

  bool setup(double px, double py, Ray& r) const {
    const auto& m = c.m;
    Vec3 ow;
    c.cam.ray(px, py, ow, r.dw);
    r.o = m.Minv * (ow - m.origin);
    r.d = m.Minv * r.dw;
    r.k = r.d.norm();
    r.d /= r.k;
    r.t0 = 0, r.t1 = std::numeric_limits<double>::infinity();
    for (int ax = 0; ax < 3; ++ax) {
      const double lo = -1.0, hi = double(m.geom.dims[ax]);
      if (std::abs(r.d[ax]) < 1e-12) {
        if (r.o[ax] < lo || r.o[ax] > hi) return false;
        continue;
      }
      double ta = (lo - r.o[ax]) / r.d[ax], tb = (hi - r.o[ax]) / r.d[ax];
      if (ta > tb) std::swap(ta, tb);
      r.t0 = std::max(r.t0, ta), r.t1 = std::min(r.t1, tb);
    }
    return r.t0 < r.t1;
  }

  // Steps along r every opt.step voxels, jumping over blocks for which skip(block max) holds;
  // visit(p, t, t_below) sees each other sample (t_below: the previous sample's t) and returns
  // false to stop.
  template <class Skip, class Visit>
  void march(const Ray& r, Skip&& skip, Visit&& visit) const {
    const auto& m = c.m;
    const Index3 n = m.geom.dims;
    double t = r.t0, t_below = r.t0;
    while (t <= r.t1) {
      const Vec3 p = r.o + t * r.d;
      const int b[3] = {m.block_of(p.x(), 0), m.block_of(p.y(), 1), m.block_of(p.z(), 2)};
      if (skip(m.block_value(b[0], b[1], b[2]))) {
        double te = r.t1 + 1;  // where the ray leaves this block's cell range
        for (int ax = 0; ax < 3; ++ax) {
          if (std::abs(r.d[ax]) < 1e-12) continue;
          const double lo = b[ax] == 0 ? -1.0 : double(b[ax] * kB);
          const double hi = b[ax] == m.nb[ax] - 1 ? double(n[ax]) : double((b[ax] + 1) * kB);
          te = std::min(te, ((r.d[ax] > 0 ? hi : lo) - r.o[ax]) / r.d[ax]);
        }
        t_below = t;
        t = std::max(te + 1e-6, t + 1e-6);
        continue;
      }
      if (!visit(p, t, t_below)) return;
      t_below = t;
      t += c.opt.step;
    }
  }

  Vec3 gradient(const Grid<float>& g, const Vec3& q) const {
    return {trilinear(g, q + Vec3(1, 0, 0)) - trilinear(g, q - Vec3(1, 0, 0)),
            trilinear(g, q + Vec3(0, 1, 0)) - trilinear(g, q - Vec3(0, 1, 0)),
            trilinear(g, q + Vec3(0, 0, 1)) - trilinear(g, q - Vec3(0, 0, 1))};
  }

  // Shaded: the first crossing of the iso-value, refined by bisection, lit by key, fill,
  // specular and rim terms on the smoothed mask's normal.
  Sample shaded(const Ray& r) const {
    const auto& m = c.m;
    Sample s;
    const float thr = m.threshold();
    march(r, [&](float bmax) { return bmax < thr; },
          [&](const Vec3& p, double t, double t_below) {
            if (trilinear(m.f, p) < m.iso) return true;
            double a0 = t_below, a1 = t;  // a0 below the iso-value, a1 above
            for (int it = 0; it < 8; ++it) {
              const double mid = 0.5 * (a0 + a1);
              (trilinear(m.f, r.o + mid * r.d) >= m.iso ? a1 : a0) = mid;
            }
            Vec3 nw = m.Minv.transpose() * gradient(m.smooth, r.o + a1 * r.d);
            nw = nw.norm() > 1e-12 ? Vec3(-nw.normalized()) : Vec3(-r.dw);
            if (nw.dot(r.dw) > 0) nw = -nw;
            const Vec3 view = -r.dw, key = c.light.key, fill = c.light.fill;
            const double dk = std::max(0.0, nw.dot(key)), df = std::max(0.0, nw.dot(fill));
            const double spec = std::pow(std::max(0.0, nw.dot((key + view).normalized())), 48.0);
            const double rim = std::pow(1.0 - std::abs(nw.dot(view)), 3.0);
            Rgb col = scaled(c.opt.surface_colour, float(0.20 + 0.80 * dk + 0.25 * df));
            col = add(col, scaled({1, 1, 1}, float(0.35 * spec)));
            col = add(col, scaled({0.55f, 0.65f, 0.85f}, float(0.22 * rim)));
            s = {gamma(col), 1.0f, float(a1 / r.k)};
            return false;
          });
    return s;
  }

  // Maximum intensity projection over the window, the faintest values faded into the background.
  Sample mip(const Ray& r) const {
    const auto& m = c.m;
    float best = -std::numeric_limits<float>::infinity();
    march(r, [&](float bmax) { return bmax <= best; },
          [&](const Vec3& p, double, double) {
            best = std::max(best, trilinear(m.f, p));
            return true;
          });
    Sample s;
    if (best == -std::numeric_limits<float>::infinity()) return s;
    const float x = std::clamp((best - m.lo) / (m.hi - m.lo), 0.0f, 1.0f);
    s.a = std::clamp(x * 6.0f, 0.0f, 1.0f);
    s.col = {x * 0.95f, x * 0.97f, x};
    if (s.a > 0) s.depth = float(r.t0 / r.k);
    return s;
  }

  // Direct volume rendering: front-to-back compositing of a bone-and-tissue transfer function,
  // each sample lit by its (two-sided) gradient; depth where the opacity passes one half.
  Sample dvr(const Ray& r) const {
    const auto& m = c.m;
    const float thr = m.threshold();
    Sample s;
    march(r, [&](float bmax) { return bmax < thr; },
          [&](const Vec3& p, double t, double) {
            const float x = (trilinear(m.f, p) - m.lo) / (m.hi - m.lo);
            if (x <= 0.02f) return true;
            const float hard = std::clamp((x - 0.3f) / 0.7f, 0.0f, 1.0f);
            const float dens = float(c.opt.opacity) * (0.006f + 0.09f * hard * hard * (3 - 2 * hard));
            const float sa = 1.0f - std::exp(-dens * float(c.opt.step));
            Rgb col = dvr_colour(x);
            if (sa > 0.004f) {
              const Vec3 gw = m.Minv.transpose() * gradient(m.f, p);
              const double gm = gw.norm();
              const double edge = std::clamp(gm / (0.1 * (m.hi - m.lo)), 0.0, 1.0);
              if (gm > 0) {
                const Vec3 nn = gw / gm, key = c.light.key;
                const double lit = 0.35 + 0.65 * std::abs(nn.dot(key)) +
                                   0.25 * std::pow(std::abs(nn.dot((key - r.dw).normalized())), 24.0);
                col = scaled(col, float(1.0 + edge * (lit - 1.0)));
              }
            }
            const float w = (1 - s.a) * sa;
            s.col = add(s.col, scaled(col, w));
            if (s.a < 0.5f && s.a + w >= 0.5f) s.depth = float(t / r.k);
            s.a += w;
            return s.a <= 0.99f;
          });
    if (s.a > 0) s.col = scaled(gamma(scaled(s.col, 1.0f / s.a)), s.a);
    return s;
  }

  Sample cast(double px, double py) const {
    Ray r;
    if (!setup(px, py, r)) return {};
    switch (c.opt.mode) {
      case RenderMode::shaded: return shaded(r);
      case RenderMode::mip: return mip(r);
      case RenderMode::dvr: return dvr(r);
    }
    return {};
  }
};

namespace {

// The skeleton overlay: nodes coloured by radius (the armature's joints ringed) and edges, with
// their own colour, coverage and depth per pixel.
struct Overlay {
  std::vector<Rgb> col;
  std::vector<float> depth, a;
};

Overlay draw_overlay(const RenderOptions& opt, const Camera& cam, const Eigen::Matrix3d& M, const Vec3& origin) {
  const int W = opt.width, H = opt.height;
  Overlay ov{std::vector<Rgb>(std::size_t(W) * H), std::vector<float>(std::size_t(W) * H, std::numeric_limits<float>::infinity()),
             std::vector<float>(std::size_t(W) * H, 0.0f)};
  if (!opt.skeleton && !opt.curves) return ov;
  const double unit = std::max(1.0, std::min(W, H) / 256.0) * opt.node_scale;
  auto disc = [&](double cx, double cy, double dep, double rad, Rgb c, bool sphere, Rgb ring, double ring_w) {
    const int x0 = int(std::floor(cx - rad - 1)), x1 = int(std::ceil(cx + rad + 1));
    const int y0 = int(std::floor(cy - rad - 1)), y1 = int(std::ceil(cy + rad + 1));
    for (int y = std::max(0, y0); y <= std::min(H - 1, y1); ++y)
      for (int x = std::max(0, x0); x <= std::min(W - 1, x1); ++x) {
        const double dx = x + 0.5 - cx, dy = y + 0.5 - cy, rr = std::sqrt(dx * dx + dy * dy);
        const double cover = std::clamp(rad + 0.5 - rr, 0.0, 1.0);
        if (cover <= 0) continue;
        const std::size_t i = std::size_t(y) * W + x;
        if (dep >= ov.depth[i] && ov.a[i] >= 1) continue;
        Rgb cc = c;
        if (sphere) {
          const double nz = std::sqrt(std::max(0.0, 1 - (rr / rad) * (rr / rad)));
          const double lit = 0.45 + 0.55 * std::max(0.0, (-dx * 0.4 - dy * 0.5) / rad + nz * 0.75);
          cc = scaled(c, float(lit));
        }
        if (ring_w > 0 && rr > rad - ring_w) cc = ring;
        if (float(dep) < ov.depth[i] && (float(cover) >= ov.a[i] || !std::isfinite(ov.depth[i])))
          ov.col[i] = cc, ov.depth[i] = float(dep), ov.a[i] = std::max(ov.a[i], float(cover));
        else if (float(cover) > ov.a[i])  // a nearer anti-aliased edge does not hide a fuller cover
          ov.col[i] = cc, ov.depth[i] = std::min(ov.depth[i], float(dep)), ov.a[i] = float(cover);
      }
  };
  if (opt.curves) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const OverlayCurve& c : *opt.curves)
      for (double v : c.value) lo = std::min(lo, v), hi = std::max(hi, v);
    for (const OverlayCurve& c : *opt.curves)
      for (std::size_t i = 0; i + 1 < c.world.size(); ++i) {
        const auto a = cam.project(c.world[i]), b = cam.project(c.world[i + 1]);
        if (!(a[2] > 0 && b[2] > 0)) continue;
        const int steps = std::max(1, int(std::hypot(b[0] - a[0], b[1] - a[1]) * 2));
        for (int s = 0; s <= steps; ++s) {
          const double f = double(s) / steps;
          const double v = c.value[i] + (c.value[i + 1] - c.value[i]) * f;
          // In front of the surface, as centreline viewers draw them; nearer curve points still
          // win over farther ones.
          disc(a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f - 1e6, 1.3 * unit,
               colour_ramp(hi > lo ? (v - lo) / (hi - lo) : 0.5), false, {}, 0);
        }
      }
  }
  if (!opt.skeleton) return ov;
  const SkeletonTree& t = *opt.skeleton;
  // Joints: the armature's (branches, ends and bends after spur pruning), as an animator sees them.
  std::vector<char> is_joint(t.nodes.size(), 0);
  if (opt.overlay_joints && !t.nodes.empty())
    for (const Joint& j : build_armature(t).joints) is_joint[std::size_t(j.node)] = 1;
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0;
  for (const auto& nd : t.nodes) dmin = std::min(dmin, nd.dt), dmax = std::max(dmax, nd.dt);
  auto world = [&](const Vec3& idx) { return origin + M * idx; };
  if (opt.overlay_edges)
    for (std::size_t i = 0; i < t.nodes.size(); ++i) {
      const int p = t.nodes[i].parent;
      if (p < 0) continue;
      const auto a = cam.project(world(t.nodes[i].position));
      const auto b = cam.project(world(t.nodes[std::size_t(p)].position));
      if (!(a[2] > 0 && b[2] > 0)) continue;
      const int steps = std::max(1, int(std::hypot(b[0] - a[0], b[1] - a[1]) * 2));
      for (int s = 0; s <= steps; ++s) {
        const double f = double(s) / steps;
        disc(a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f, a[2] + (b[2] - a[2]) * f + 0.5, 0.8 * unit,
             {0.93f, 0.93f, 0.97f}, false, {}, 0);
      }
    }
  if (opt.overlay_nodes)
    for (std::size_t i = 0; i < t.nodes.size(); ++i) {
      const auto q = cam.project(world(t.nodes[i].position));
      if (!(q[2] > 0)) continue;
      const Rgb c = colour_ramp(dmax > dmin ? (t.nodes[i].dt - dmin) / (dmax - dmin) : 0.5);
      disc(q[0], q[1], q[2], (is_joint[i] ? 2.6 : 1.6) * unit, c, true, {1, 1, 1}, is_joint[i] ? 0.8 * unit : 0);
    }
  return ov;
}

// Anti-aliases the silhouette of the shaded surface: 4 more rays where coverage changes.
void antialias_silhouette(const RayCaster& rc, int W, int H, std::vector<Sample>& px) {
  std::vector<char> edge(std::size_t(W) * H, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      const bool hit = px[i].a > 0;
      const int nbr[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
      for (const auto& q : nbr)
        if (q[0] >= 0 && q[1] >= 0 && q[0] < W && q[1] < H && (px[std::size_t(q[1]) * W + q[0]].a > 0) != hit) edge[i] = 1;
    }
  tbb::parallel_for(0, H, [&](int y) {
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      if (!edge[i]) continue;
      Rgb acc = scaled(px[i].col, px[i].a);
      float aa = px[i].a;
      const double off[4][2] = {{0.25, 0.25}, {0.75, 0.25}, {0.25, 0.75}, {0.75, 0.75}};
      for (const auto& o : off) {
        const Sample s = rc.cast(x + o[0], y + o[1]);
        acc = add(acc, scaled(s.col, s.a));
        aa += s.a;
      }
      if (aa > 0) px[i].col = scaled(acc, 1.0f / aa);
      px[i].a = aa / 5.0f;  // depth stays the centre ray's
    }
  });
}

// Background, the surface (with its opacity) and the overlay, by depth.
Image composite(const RenderOptions& opt, const std::vector<Sample>& px, const Overlay& ov) {
  const int W = opt.width, H = opt.height;
  const float so = opt.surface_opacity >= 0 ? float(opt.surface_opacity) : (opt.skeleton || opt.curves ? 0.35f : 1.0f);
  Image img(W, H);
  for (int y = 0; y < H; ++y) {
    const Rgb bg = mix(opt.background_top, opt.background_bottom, float(y) / std::max(1, H - 1));
    for (int x = 0; x < W; ++x) {
      const std::size_t i = std::size_t(y) * W + x;
      const Sample& s = px[i];
      const float sa = s.a * (opt.mode == RenderMode::shaded ? so : 1.0f);
      const Rgb sc = opt.mode == RenderMode::dvr ? s.col : scaled(s.col, s.a);  // dvr is premultiplied
      const Rgb sc_eff = opt.mode == RenderMode::shaded ? scaled(sc, so) : sc;
      Rgb c = bg;
      if (ov.a[i] > 0 && ov.depth[i] >= s.depth) c = mix(c, ov.col[i], ov.a[i]);  // behind the surface
      c = add(scaled(c, 1 - sa), sc_eff);
      if (ov.a[i] > 0 && ov.depth[i] < s.depth) c = mix(c, ov.col[i], ov.a[i]);  // in front
      img.set(x, y, c);
    }
  }
  return img;
}

}  // namespace

Image VolumeRenderer::render(const RenderOptions& opt, Progress& progress) const { return render(opt, nullptr, progress); }

Image VolumeRenderer::render(const RenderOptions& opt, std::vector<float>* depth, Progress& progress) const {
  opt.validate();
  const Impl& m = *impl_;
  const Camera cam = camera(opt);
  const int W = opt.width, H = opt.height;
  const Lights light{(-cam.forward + 0.9 * cam.up - 0.7 * cam.right).normalized(),
                     (-cam.forward + 0.8 * cam.right - 0.3 * cam.up).normalized()};
  const RayContext ctx{m, cam, opt, light};
  const RayCaster rc{ctx};
  std::vector<Sample> px(std::size_t(W) * H);
  tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& r) {
    progress.check();
    for (int y = r.begin(); y < r.end(); ++y)
      for (int x = 0; x < W; ++x) px[std::size_t(y) * W + x] = rc.cast(x + 0.5, y + 0.5);
    progress.update("render", double(r.end()) / H);
  });
  if (opt.mode == RenderMode::shaded) antialias_silhouette(rc, W, H, px);
  if (depth) {
    depth->resize(px.size());
    for (std::size_t i = 0; i < px.size(); ++i) (*depth)[i] = px[i].depth;
  }
  return composite(opt, px, draw_overlay(opt, cam, m.M, m.origin));
}

Image render(const AnyGrid& volume, const RenderOptions& opt, Progress& progress) {
  opt.validate();
  const VolumeRenderer r(volume, opt.mode, opt.iso, opt.window);
  return r.render(opt, progress);
}

double default_iso(const AnyGrid& volume) {
  const auto range = value_range(volume);
  return (range[0] >= 0 && range[1] <= 1) ? 0.5 : 0.5 * (range[0] + range[1]);
}

std::vector<OverlayCurve> network_curves(const Network& net) {
  std::vector<OverlayCurve> curves;
  curves.reserve(net.branches.size());
  for (const NetworkBranch& b : net.branches) {
    OverlayCurve oc;
    for (const PathSample& s : b.line.samples) oc.world.push_back(s.world), oc.value.push_back(s.radius_mm);
    curves.push_back(std::move(oc));
  }
  return curves;
}

void check_overlay_grid(const Geometry& overlay, const Geometry& volume, std::string_view what, std::string_view on) {
  if (overlay.dims != volume.dims)
    throw InvalidData("'" + std::string(what) + "' was made on a grid of other dimensions than '" + std::string(on) + "'");
}

}  // namespace voxrig
