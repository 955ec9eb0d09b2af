// Fly-through frames: seen from inside, the wall at the right distance, thread-independent.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/render/flythrough.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;

namespace {

// A straight tube along x from x0 to x1 (round caps) of radius r, axis at y = z = c.
Mask capsule(int nx, int n, double x0, double x1, double r) {
  Mask m(fixtures::dims(nx, n, n), 0);
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x = std::clamp(double(i), x0, x1);
        m(i, j, k) = std::hypot(i - x, j - c, k - c) <= r;
      }
  return m;
}

}  // namespace

TEST(FlyThrough, FirstFrameIsSeenFromInsideAndTheCapIsWhereItShouldBe) {
  const double r = 7;
  const Mask m = capsule(90, 25, 10, 75, r);  // axis on voxel centres (12, 12)
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(m, {.thinness = 2.0}));
  const BallSet balls(t);
  const Centerline line = path_between(t, node_at(t, balls, Vec3(20, 12, 12)), node_at(t, balls, Vec3(60, 12, 12)));
  FlyThroughOptions opt;
  opt.width = opt.height = 64;
  opt.inset = opt.label = opt.tree_ahead = false;
  const EndoscopyRenderer view(t, line, opt);
  std::vector<float> depth;
  const Image last = view.frame(line.samples.size() - 1, &depth);
  // Every pixel hits the wall (the tube is closed): nothing is the black of a ray that leaves.
  for (int y = 0; y < opt.height; ++y)
    for (int x = 0; x < opt.width; ++x) {
      ASSERT_TRUE(std::isfinite(depth[std::size_t(y) * opt.width + x])) << x << "," << y;
      const Rgb c = last.get(x, y);
      ASSERT_GT(c.r + c.g + c.b, 0.05f) << x << "," << y;
    }
  // Looking down +x from the last sample: the centre ray meets the cap at x = 75 + r.
  const double eye_x = line.samples.back().world.x();
  const float centre = depth[std::size_t(opt.height / 2) * opt.width + opt.width / 2];
  EXPECT_NEAR(centre, 75 + r - eye_x, 1.5) << "eye at x = " << eye_x;
  // A wall ray hits at about the radius at 90 degrees off axis; at the image's edge (35 degrees
  // off axis) no nearer than r.
  EXPECT_GE(depth[std::size_t(opt.height / 2) * opt.width], r - 1.5);
}

TEST(FlyThrough, FramesDoNotDependOnTheThreadCount) {
  const Mask m = capsule(60, 21, 8, 50, 5);
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(m, {.thinness = 2.0}));
  const auto e = longest_path_ends(t);
  const Centerline line = path_between(t, e[0], e[1]);
  FlyThroughOptions opt;
  opt.width = 96, opt.height = 64;
  const EndoscopyRenderer r(t, line, opt);
  Image one;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = r.frame(3);
  }
  const Image two = r.frame(3);
  EXPECT_EQ(one.rgb, two.rgb);
  EXPECT_THROW(r.frame(line.samples.size()), InvalidArgument);
}

TEST(FlyThrough, OptionsAreChecked) {
  FlyThroughOptions o;
  o.width = 511;
  EXPECT_THROW(o.validate(), InvalidArgument);  // odd: H.264 needs even sizes
  o.width = 512, o.fov = 200;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o.fov = 70, o.fps = 0;
  EXPECT_THROW(o.validate(), InvalidArgument);
}
