#include "voxrig/render/flythrough.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

#include "trilinear.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/filter/filter.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"

namespace voxrig {

void FlyThroughOptions::validate() const {
  if (width < 2 || height < 2 || width > 8192 || height > 8192 || width % 2 || height % 2)
    throw InvalidArgument("fly-through size " + std::to_string(width) + "x" + std::to_string(height) +
                          " must be even numbers in 2..8192 (H.264 halves the colour planes)");
  if (!(fov > 10 && fov < 150)) throw InvalidArgument("the fly-through field of view must be in (10, 150) degrees");
  if (!(fps > 0 && fps <= 240)) throw InvalidArgument("the frame rate must be in (0, 240]");
}

struct EndoscopyRenderer::Impl {
  const SkeletonTree* tree = nullptr;
  const Centerline* path = nullptr;
  FlyThroughOptions opt;
  Geometry crop;          // the lumen's box on the tree's grid
  Grid<float> lumen;      // 0/1
  Grid<float> smooth;     // for normals
  Grid<std::uint8_t> skip;  // per voxel: a safe step (voxels, <= 255) from its neighbourhood
  Eigen::Matrix3d M, Minv;
  Vec3 origin;
  Image overview;         // the inset, path drawn
  Camera overview_cam;
  int inset_x = 0, inset_y = 0;
  double light_range = 10;  // mm: the headlight's fall-off distance

  Camera camera_at(const PathSample& s) const {
    Camera c;
    c.width = opt.width, c.height = opt.height;
    c.orthographic = false;
    c.eye = c.centre = s.world;
    c.forward = s.forward;
    c.up = s.up;
    c.right = s.forward.cross(s.up).normalized();
    c.focal = (opt.height / 2.0) / std::tan(opt.fov * std::numbers::pi / 360);
    return c;
  }
};

namespace {

// v^(1/2.2) for v in [0, 1], from a 4096-entry table.
float gamma_lut(float v) {
  static const std::array<float, 4097> lut = [] {
    std::array<float, 4097> t{};
    for (int i = 0; i <= 4096; ++i) t[std::size_t(i)] = std::pow(float(i) / 4096.0f, 1.0f / 2.2f);
    return t;
  }();
  return lut[std::size_t(std::clamp(v, 0.0f, 1.0f) * 4096.0f + 0.5f)];
}

constexpr double kFine = 2.0;  // voxels: the step near the wall (a crossing is then bisected)

// The lumen's box: every ball's extent, clipped to the grid, one voxel of margin.
Geometry lumen_box(const SkeletonTree& t, Index3& lo) {
  const double mm = t.metric.unit_mm(t.grid);
  Vec3 a = Vec3::Constant(std::numeric_limits<double>::infinity()), b = -a;
  for (const TreeNode& n : t.nodes) {
    Vec3 ext;
    for (int k = 0; k < 3; ++k) ext[k] = 0.36 * n.dt * mm * 3 / t.grid.spacing[k] + 2;  // >= the chamfer ball's reach
    if (t.metric.kind == MetricKind::euclidean)
      for (int k = 0; k < 3; ++k) ext[k] = n.dt / t.grid.spacing[k] + 2;
    a = a.cwiseMin(n.position - ext), b = b.cwiseMax(n.position + ext);
  }
  Index3 hi;
  for (int k = 0; k < 3; ++k) {
    lo[k] = std::clamp(int(std::floor(a[k])), 0, t.grid.dims[k] - 1);
    hi[k] = std::clamp(int(std::ceil(b[k])), 0, t.grid.dims[k] - 1);
  }
  Geometry g = t.grid;
  g.dims = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  const Vec3 o = t.grid.index_to_world(Vec3(lo[0], lo[1], lo[2]));
  g.origin = {o.x(), o.y(), o.z()};
  return g;
}

void draw_line(Image& img, double x0, double y0, double x1, double y1, Rgb c, float a, double width) {
  const int steps = std::max(1, int(std::hypot(x1 - x0, y1 - y0) * 2));
  for (int s = 0; s <= steps; ++s) {
    const double f = double(s) / steps, x = x0 + (x1 - x0) * f, y = y0 + (y1 - y0) * f;
    for (int yy = int(std::floor(y - width)); yy <= int(std::ceil(y + width)); ++yy)
      for (int xx = int(std::floor(x - width)); xx <= int(std::ceil(x + width)); ++xx) {
        const double d = std::hypot(xx + 0.5 - x, yy + 0.5 - y);
        const float cover = float(std::clamp(width + 0.5 - d, 0.0, 1.0));
        if (cover > 0 && xx >= 0 && yy >= 0 && xx < img.width && yy < img.height) img.blend(xx, yy, c, a * cover / float(steps > 1 ? 2 : 1));
      }
  }
}

void draw_dot(Image& img, double x, double y, double r, Rgb c, float a = 1.0f) {
  for (int yy = int(std::floor(y - r - 1)); yy <= int(std::ceil(y + r + 1)); ++yy)
    for (int xx = int(std::floor(x - r - 1)); xx <= int(std::ceil(x + r + 1)); ++xx) {
      const float cover = float(std::clamp(r + 0.5 - std::hypot(xx + 0.5 - x, yy + 0.5 - y), 0.0, 1.0));
      if (cover > 0 && xx >= 0 && yy >= 0 && xx < img.width && yy < img.height) img.blend(xx, yy, c, a * cover);
    }
}

}  // namespace

EndoscopyRenderer::EndoscopyRenderer(const SkeletonTree& tree, const Centerline& path, const FlyThroughOptions& opt,
                                     Progress& progress)
    : impl_(std::make_unique<Impl>()) {
  opt.validate();
  if (path.samples.empty()) throw InvalidArgument("the fly-through path has no samples");
  Impl& m = *impl_;
  m.tree = &tree, m.path = &path, m.opt = opt;
  Index3 lo;
  m.crop = lumen_box(tree, lo);
  std::vector<Ball> balls = balls_of(tree);
  for (Ball& b : balls) b.centre -= Vec3(lo[0], lo[1], lo[2]);
  RegrowOptions ro;
  ro.metric = tree.metric;
  progress.update("fly-through: regrow", 0);
  const Mask mask = regrow(m.crop, balls, ro);
  m.lumen = Grid<float>(m.crop, 0.0f);
  for (std::size_t i = 0; i < mask.size(); ++i) m.lumen.values()[i] = mask.values()[i] ? 1.0f : 0.0f;
  progress.update("fly-through: distances", 0.3);
  m.smooth = gaussian_blur(m.lumen, 1.2);
  {
    // The safe step of a voxel: its EDT (in index units at most: over the largest spacing) less
    // 2.6, in whole voxels, as bytes so the march's lookups stay in cache.
    Mask inner(m.crop, 0);
    for (std::size_t i = 0; i < inner.size(); ++i) inner.values()[i] = m.smooth.values()[i] >= 0.5f;
    const Grid<float> dist = euclidean_distance(inner);
    const double scale = 1.0 / std::max({m.crop.spacing[0], m.crop.spacing[1], m.crop.spacing[2]});
    m.skip = Grid<std::uint8_t>(m.crop, 0);
    for (std::size_t i = 0; i < dist.size(); ++i)
      m.skip.values()[i] = std::uint8_t(std::clamp(std::floor(dist.values()[i] * scale - 2.6), 0.0, 255.0));
  }
  const Eigen::Matrix4d A = m.crop.index_to_world_matrix();
  m.M = A.block<3, 3>(0, 0);
  m.Minv = m.M.inverse();
  m.origin = A.block<3, 1>(0, 3);
  m.light_range = std::max(2.0, 2.0 * path.mean_radius_mm);
  if (opt.inset) {
    progress.update("fly-through: overview", 0.6);
    RenderOptions ro2;
    const int side = std::max(48, std::min(opt.width, opt.height) / 4) & ~1;
    ro2.width = ro2.height = side;
    ro2.azimuth = -60, ro2.elevation = 15;
    ro2.surface_opacity = 0.55;
    const VolumeRenderer vr(mask, RenderMode::shaded);
    m.overview = vr.render(ro2);
    m.overview_cam = vr.camera(ro2);
    for (std::size_t i = 1; i < path.samples.size(); ++i) {
      const auto a = m.overview_cam.project(path.samples[i - 1].world), b = m.overview_cam.project(path.samples[i].world);
      draw_line(m.overview, a[0], a[1], b[0], b[1], {1.0f, 0.85f, 0.2f}, 0.9f, 0.7);
    }
    m.inset_x = opt.width - side - 8, m.inset_y = 8;
  }
}

EndoscopyRenderer::~EndoscopyRenderer() = default;

Image EndoscopyRenderer::frame(std::size_t i) const { return frame(i, nullptr); }

Image EndoscopyRenderer::frame(std::size_t i, std::vector<float>* depth_out) const {
  const Impl& m = *impl_;
  if (i >= m.path->samples.size()) throw InvalidArgument("fly-through frame " + std::to_string(i) + " is past the path's end");
  const PathSample& s = m.path->samples[i];
  const Camera cam = m.camera_at(s);
  const int W = m.opt.width, H = m.opt.height;
  Image img(W, H);
  std::vector<float> depth(std::size_t(W) * H, std::numeric_limits<float>::infinity());
  const Index3 n = m.crop.dims;
  const Rgb tissue{0.86f, 0.46f, 0.40f}, miss{0.0f, 0.0f, 0.0f};
  const Vec3 eye_i = m.Minv * (cam.eye - m.origin);
  const bool inside = trilinear(m.smooth, eye_i) >= 0.5f;
  tbb::parallel_for(tbb::blocked_range<int>(0, H, 4), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        Vec3 o, dw;
        cam.ray(x + 0.5, y + 0.5, o, dw);
        Vec3 d = m.Minv * dw;
        const double k = d.norm();  // index units per mm
        d /= k;
        // Clip to the crop's trilinear support.
        double t0 = 0, t1 = std::numeric_limits<double>::infinity();
        for (int ax = 0; ax < 3; ++ax) {
          if (std::abs(d[ax]) < 1e-12) continue;
          double ta = (-1.0 - eye_i[ax]) / d[ax], tb = (double(n[ax]) - eye_i[ax]) / d[ax];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta), t1 = std::min(t1, tb);
        }
        Rgb col = miss;
        double t = t0, tprev = t0;
        while (t <= t1) {
          const Vec3 p = eye_i + t * d;
          const int vx = int(std::floor(p.x() + 0.5)), vy = int(std::floor(p.y() + 0.5)), vz = int(std::floor(p.z() + 0.5));
          double step = kFine;
          if (inside && vx >= 0 && vy >= 0 && vz >= 0 && vx < n[0] && vy < n[1] && vz < n[2])
            step = std::max(kFine, double(m.skip(vx, vy, vz)));
          if (step <= kFine && ((trilinear(m.smooth, p) >= 0.5f) != inside)) {
            double a0 = tprev, a1 = t;
            for (int it = 0; it < 8; ++it) {  // 2 / 256 voxel
              const double mid = 0.5 * (a0 + a1);
              (((trilinear(m.smooth, eye_i + mid * d) >= 0.5f) != inside) ? a1 : a0) = mid;
            }
            const Vec3 q = eye_i + a1 * d;
            Vec3 g(trilinear(m.smooth, q + Vec3(1, 0, 0)) - trilinear(m.smooth, q - Vec3(1, 0, 0)),
                   trilinear(m.smooth, q + Vec3(0, 1, 0)) - trilinear(m.smooth, q - Vec3(0, 1, 0)),
                   trilinear(m.smooth, q + Vec3(0, 0, 1)) - trilinear(m.smooth, q - Vec3(0, 0, 1)));
            Vec3 nw = m.Minv.transpose() * g;
            nw = nw.norm() > 1e-12 ? Vec3(nw.normalized()) : Vec3(-dw);
            if (nw.dot(dw) > 0) nw = -nw;
            const double dist = a1 / k;  // mm
            const double lam = std::max(0.0, -nw.dot(dw));
            const double l2 = lam * lam, l4 = l2 * l2, l8 = l4 * l4, l32 = (l8 * l8) * (l8 * l8);
            const double spec = l32 * l8;  // lam^40
            const double rel = dist / m.light_range, fall = 1.0 / (1.0 + rel * rel);
            const float lit = float(0.22 + 0.78 * fall * (0.15 + 0.85 * lam));  // never as dark as a miss
            col = {tissue.r * lit + float(0.35 * spec * fall), tissue.g * lit + float(0.30 * spec * fall),
                   tissue.b * lit + float(0.30 * spec * fall)};
            depth[std::size_t(y) * W + x] = float(dist);
            break;
          }
          tprev = t;
          t += step;
        }
        img.set(x, y, {gamma_lut(col.r), gamma_lut(col.g), gamma_lut(col.b)});
      }
  });
  // The tree ahead, faint, where the wall does not hide it: its nodes as dots, and its edges
  // where both ends are well ahead of the eye (an edge passing beside the eye would smear).
  if (m.opt.tree_ahead) {
    const SkeletonTree& t = *m.tree;
    const double dot = std::max(0.8, H / 400.0), near = 0.5 * s.radius_mm;
    auto visible = [&](const std::array<double, 3>& q) {
      if (!(q[2] > near) || !(q[0] >= 0 && q[1] >= 0 && q[0] < W && q[1] < H)) return false;
      return q[2] <= depth[std::size_t(q[1]) * W + std::size_t(q[0])] + 0.5;
    };
    std::vector<std::array<double, 3>> proj(t.nodes.size());
    for (std::size_t v = 0; v < t.nodes.size(); ++v) proj[v] = cam.project(t.grid.index_to_world(t.nodes[v].position));
    for (std::size_t v = 0; v < t.nodes.size(); ++v) {
      if (!visible(proj[v])) continue;
      const float fade = float(0.55 / (1.0 + proj[v][2] / (4 * m.light_range)));
      draw_dot(img, proj[v][0], proj[v][1], dot, {0.55f, 0.9f, 1.0f}, fade);
      const int p = t.nodes[v].parent;
      if (p < 0 || !visible(proj[std::size_t(p)])) continue;
      const auto &a = proj[v], &b = proj[std::size_t(p)];
      if (std::hypot(b[0] - a[0], b[1] - a[1]) < W / 4.0) draw_line(img, a[0], a[1], b[0], b[1], {0.55f, 0.9f, 1.0f}, fade * 0.6f, dot * 0.4);
    }
  }
  if (m.opt.inset && m.overview.width > 0) {
    const int side = m.overview.width;
    for (int y = -1; y <= side; ++y)
      for (int x = -1; x <= side; ++x) {
        const int X = m.inset_x + x, Y = m.inset_y + y;
        if (X < 0 || Y < 0 || X >= W || Y >= H) continue;
        if (x < 0 || y < 0 || x == side || y == side) img.set(X, Y, {0.8f, 0.8f, 0.85f});
        else img.set(X, Y, m.overview.get(x, y));
      }
    const auto q = m.overview_cam.project(s.world), f = m.overview_cam.project(s.world + s.forward * (2 * m.light_range));
    draw_line(img, m.inset_x + q[0], m.inset_y + q[1], m.inset_x + f[0], m.inset_y + f[1], {1.0f, 0.3f, 0.2f}, 1.0f, 0.6);
    draw_dot(img, m.inset_x + q[0], m.inset_y + q[1], std::max(2.0, side / 40.0), {1.0f, 0.25f, 0.2f});
  }
  if (m.opt.label) {
    char text[96];
    std::snprintf(text, sizeof text, "s %.1f mm  r %.1f mm", s.s_mm, s.radius_mm);
    const int scale = std::max(1, H / 256);
    draw_text(img, 8, H - 8 - 8 * scale, text, {0.9f, 0.9f, 0.9f}, scale);
  }
  if (depth_out) *depth_out = std::move(depth);
  return img;
}

void write_fly_through(const std::filesystem::path& video, const SkeletonTree& tree, const Centerline& path,
                       const FlyThroughOptions& opt, Progress& progress) {
  const EndoscopyRenderer r(tree, path, opt, progress);
  const int frames = int(path.samples.size());
  encode_video(video, frames, opt.fps, [&](int i) {
    progress.check();
    progress.update("fly-through", double(i) / frames);
    return r.frame(std::size_t(i));
  }, progress);
}

}  // namespace voxrig
