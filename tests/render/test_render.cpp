#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/render/image.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {
RenderOptions axis_view(double az, double el, int w, int h) {
  RenderOptions o;
  o.width = w, o.height = h;
  o.azimuth = az, o.elevation = el;
  o.fit = Fit::grid;
  o.scale = 1.0;  // one pixel per voxel (unit spacing)
  return o;
}

bool same(Rgb a, Rgb b) { return std::abs(a.r - b.r) + std::abs(a.g - b.g) + std::abs(a.b - b.b) < 1e-6f; }
}  // namespace

// Looking down -z at one pixel per voxel: image x = voxel x, image row = ny-1-y.
TEST(Render, SilhouetteAlongZEqualsTheMaskProjection) {
  const Mask m = generate_insect().mask;
  const VolumeRenderer r{AnyGrid(m), RenderMode::shaded};
  const RenderOptions o = axis_view(-90, 90, m.nx(), m.ny());
  std::vector<float> depth;
  const Image img = r.render(o, &depth);
  int mismatched = 0;
  for (int y = 0; y < m.ny(); ++y)
    for (int x = 0; x < m.nx(); ++x) {
      bool proj = false;
      for (int z = 0; z < m.nz() && !proj; ++z) proj = m(x, m.ny() - 1 - y, z);
      const bool hit = std::isfinite(depth[std::size_t(y) * m.nx() + x]);
      mismatched += proj != hit;
    }
  EXPECT_EQ(mismatched, 0);
  // Colours: background exactly where nothing projects, except a one-pixel anti-aliased rim.
  int wrong = 0;
  for (int y = 1; y < m.ny() - 1; ++y)
    for (int x = 1; x < m.nx() - 1; ++x) {
      bool near = false, proj = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          for (int z = 0; z < m.nz(); ++z)
            if (m(x + dx, m.ny() - 1 - (y + dy), z)) {
              near = true;
              if (dx == 0 && dy == 0) proj = true;
            }
      const Rgb bg = {o.background_top.r + (o.background_bottom.r - o.background_top.r) * float(y) / float(m.ny() - 1),
                      o.background_top.g + (o.background_bottom.g - o.background_top.g) * float(y) / float(m.ny() - 1),
                      o.background_top.b + (o.background_bottom.b - o.background_top.b) * float(y) / float(m.ny() - 1)};
      const Rgb c = img.get(x, y);
      const bool is_bg = std::abs(c.r - bg.r) < 0.01f && std::abs(c.g - bg.g) < 0.01f && std::abs(c.b - bg.b) < 0.01f;
      if (!near && !is_bg) ++wrong;  // far from the object: must be background
      if (proj && is_bg) ++wrong;    // object pixels are shaded
    }
  EXPECT_EQ(wrong, 0);
}

// Looking along -x: image x = voxel y, image row = nz-1-z.
TEST(Render, SilhouetteAlongXEqualsTheMaskProjection) {
  const Mask m = generate_insect().mask;
  const VolumeRenderer r{AnyGrid(m), RenderMode::shaded};
  std::vector<float> depth;
  r.render(axis_view(0, 0, m.ny(), m.nz()), &depth);
  int mismatched = 0;
  for (int v = 0; v < m.nz(); ++v)
    for (int u = 0; u < m.ny(); ++u) {
      bool proj = false;
      for (int x = 0; x < m.nx() && !proj; ++x) proj = m(x, u, m.nz() - 1 - v);
      mismatched += proj != std::isfinite(depth[std::size_t(v) * m.ny() + u]);
    }
  EXPECT_EQ(mismatched, 0);
}

TEST(Render, PicturesAreNotConstant) {
  const Mask m = generate_insect().mask;
  for (auto mode : {RenderMode::shaded, RenderMode::mip, RenderMode::dvr}) {
    RenderOptions o;
    o.mode = mode;
    o.width = 160, o.height = 120;
    const Image img = render(AnyGrid(m), o);
    double mean = 0, var = 0;
    for (auto b : img.rgb) mean += b;
    mean /= double(img.rgb.size());
    for (auto b : img.rgb) var += (b - mean) * (b - mean);
    EXPECT_GT(var / double(img.rgb.size()), 100.0);
  }
}

TEST(Render, GreyVolumesInEveryMode) {
  const Grid<float> ph = generate_phantom(64);
  for (auto mode : {RenderMode::shaded, RenderMode::mip, RenderMode::dvr}) {
    RenderOptions o;
    o.mode = mode;
    o.iso = 500;
    o.width = o.height = 96;
    const Image img = render(AnyGrid(ph), o);
    // The centre of the picture is the head, the corner is background.
    const Rgb c = img.get(48, 48), corner = img.get(2, 2);
    EXPECT_FALSE(same(c, corner));
  }
}

TEST(Render, OverlayNodesLandOnTheirProjections) {
  const Mask m = generate_insect().mask;
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(m, {.thinness = 2.6}));
  const VolumeRenderer r{AnyGrid(m), RenderMode::shaded};
  RenderOptions o;
  o.width = o.height = 256;
  o.surface_opacity = 0;  // only the background and the overlay
  const Image plain = r.render(o);
  o.skeleton = &t;
  o.overlay_edges = false;
  const Image over = r.render(o);
  const Camera cam = r.camera(o);
  int off = 0;
  for (const auto& n : t.nodes) {
    const auto p = cam.project(m.geometry().index_to_world(n.position));
    const int x = int(std::floor(p[0])), y = int(std::floor(p[1]));
    ASSERT_TRUE(x >= 0 && y >= 0 && x < 256 && y < 256);
    off += same(plain.get(x, y), over.get(x, y));
  }
  EXPECT_EQ(off, 0);
}

TEST(Render, PerspectiveCentresTheObject) {
  const Mask m = generate_ellipsoid();
  RenderOptions o;
  o.projection = Projection::perspective;
  o.width = o.height = 101;
  const VolumeRenderer r{AnyGrid(m), RenderMode::shaded};
  std::vector<float> depth;
  r.render(o, &depth);
  EXPECT_TRUE(std::isfinite(depth[50 * 101 + 50]));
  EXPECT_FALSE(std::isfinite(depth[0]));
}

TEST(Render, TwoViewsRenderedAtOnceOnOneRendererMatchTheirSerialRenders) {
  // render() was const but wrote a mutable depth buffer: two threads rendering on one renderer
  // raced on it (ThreadSanitizer and ASan builds saw the resize under the other's writes).
  const Mask m = generate_insect().mask;
  const VolumeRenderer r{AnyGrid(m), RenderMode::shaded};
  RenderOptions a, b;
  a.width = a.height = b.width = 96;
  b.height = 64;
  b.azimuth = 120;
  std::vector<float> da_serial, db_serial;
  const Image ia = r.render(a, &da_serial), ib = r.render(b, &db_serial);
  Image pa, pb;
  std::vector<float> da, db;
  std::thread ta([&] { pa = r.render(a, &da); });
  std::thread tb([&] { pb = r.render(b, &db); });
  ta.join(), tb.join();
  EXPECT_EQ(pa.rgb, ia.rgb);
  EXPECT_EQ(pb.rgb, ib.rgb);
  EXPECT_EQ(da, da_serial);
  EXPECT_EQ(db, db_serial);
}

TEST(Render, IdenticalForAnyThreadCount) {
  const Mask m = generate_insect().mask;
  RenderOptions o;
  o.width = o.height = 128;
  Image a, b;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    a = render(AnyGrid(m), o);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    b = render(AnyGrid(m), o);
  }
  EXPECT_EQ(a.rgb, b.rgb);
}

TEST(Render, BadOptions) {
  RenderOptions o;
  o.width = 0;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o.width = 16385;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = {};
  o.azimuth = std::nan("");
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = {};
  o.elevation = INFINITY;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = {};
  o.window = std::array<double, 2>{5, 5};
  EXPECT_THROW(o.validate(), InvalidArgument);
}

namespace {
std::atomic<int> g_sigpipe_seen{0};
void count_sigpipe(int) { g_sigpipe_seen.fetch_add(1); }
}  // namespace

