#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;

namespace {
std::vector<Ball> all_object_balls(const Mask& m) {
  const DistanceField d = chamfer345(m);
  std::vector<Ball> b;
  for (int k = 0; k < m.nz(); ++k)
    for (int j = 0; j < m.ny(); ++j)
      for (int i = 0; i < m.nx(); ++i)
        if (m(i, j, k)) b.push_back({Vec3(i, j, k), double(d(i, j, k))});
  return b;
}

// The definition, voxel by voxel.
Mask brute_force(const Geometry& g, const std::vector<Ball>& balls, BallShape shape) {
  Mask m(g);
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i)
        for (const Ball& b : balls) {
          const Vec3 d = Vec3(i, j, k) - b.centre;
          const bool in = shape == BallShape::chamfer345 ? n345(d.x(), d.y(), d.z()) < b.radius
                                                         : d.norm() < b.radius / 3;
          if (in) {
            m(i, j, k) = 1;
            break;
          }
        }
  return m;
}
}  // namespace

TEST(Regrow, SingleBallShapes) {
  const Geometry g = dims(9, 9, 9);
  const std::vector<Ball> r3{{Vec3(4, 4, 4), 3.0}};
  EXPECT_EQ(count_nonzero(regrow(g, r3)), 1u);  // strict: only the centre
  const std::vector<Ball> r4{{Vec3(4, 4, 4), 4.0}};
  EXPECT_EQ(count_nonzero(regrow(g, r4)), 7u);  // centre + 6 faces
  const std::vector<Ball> r6{{Vec3(4, 4, 4), 6.0}};
  EXPECT_EQ(count_nonzero(regrow(g, r6)), 1u + 6 + 12 + 8);  // the 3^3 block: N345 <= 5
}

TEST(Regrow, AllObjectVoxelsRebuildTheObjectExactly) {
  std::vector<Mask> cases{generate_ellipsoid(), fixtures::ball_mask(23, 10.3)};
  for (unsigned seed = 1; seed <= 5; ++seed) cases.push_back(fixtures::random_mask(26, 22, 20, seed, 0.6));
  for (const Mask& m : cases) {
    const Quality q = compare(m, regrow(m.geometry(), all_object_balls(m)));
    EXPECT_EQ(q.missing, 0u);
    EXPECT_EQ(q.extra, 0u);
    EXPECT_DOUBLE_EQ(q.dice, 1.0);
  }
}

TEST(Regrow, AnySubsetStaysInsideTheObject) {
  std::mt19937 rng(7);
  const Mask m = fixtures::random_mask(30, 30, 30, 3, 0.6, 2);
  auto balls = all_object_balls(m);
  std::shuffle(balls.begin(), balls.end(), rng);
  balls.resize(balls.size() / 7);
  const Quality q = compare(m, regrow(m.geometry(), balls));
  EXPECT_EQ(q.extra, 0u);
  EXPECT_GT(q.rebuilt, 0u);
}

TEST(Regrow, SpanFillMatchesDefinitionForRealCentres) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> c(-3, 20), r(0.5, 25);
  const Geometry g = dims(18, 17, 16);
  for (auto shape : {BallShape::chamfer345, BallShape::euclidean}) {
    std::vector<Ball> balls;
    for (int i = 0; i < 12; ++i) balls.push_back({Vec3(c(rng), c(rng), c(rng)), r(rng)});
    // Integer centres too (the integer path), radii integer.
    for (int i = 0; i < 6; ++i)
      balls.push_back({Vec3(std::floor(c(rng)), std::floor(c(rng)), std::floor(c(rng))), std::floor(r(rng))});
    const Mask fast = regrow(g, balls, {.shape = shape});
    const Mask ref = brute_force(g, balls, shape);
    EXPECT_EQ(fast.values(), ref.values()) << (shape == BallShape::euclidean ? "euclidean" : "chamfer");
  }
}

TEST(Regrow, IdenticalForAnyThreadCount) {
  const Insect in = generate_insect();
  const auto balls = all_object_balls(in.mask);
  Mask one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = regrow(in.mask.geometry(), balls);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = regrow(in.mask.geometry(), balls);
  }
  EXPECT_EQ(one.values(), two.values());
  EXPECT_EQ(one.values(), in.mask.values());
}

TEST(Regrow, BallsOutsideOrHugeAreClipped) {
  const Geometry g = dims(8, 8, 8);
  const std::vector<Ball> b{{Vec3(-100, 4, 4), 30}, {Vec3(4, 4, 4), 1e12}, {Vec3(1e15, 0, 0), 5}};
  const Mask m = regrow(g, b);
  EXPECT_EQ(count_nonzero(m), 512u);
  const std::vector<Ball> nan{{Vec3(std::nan(""), 0, 0), 5}};
  EXPECT_THROW(regrow(g, nan), InvalidData);
}

TEST(Quality, Counts) {
  Mask a(dims(4, 1, 1)), b(dims(4, 1, 1));
  a.values() = {1, 1, 1, 0};
  b.values() = {0, 1, 1, 1};
  const Quality q = compare(a, b);
  EXPECT_EQ(q.object, 3u);
  EXPECT_EQ(q.rebuilt, 3u);
  EXPECT_EQ(q.missing, 1u);
  EXPECT_EQ(q.extra, 1u);
  EXPECT_DOUBLE_EQ(q.dice, 4.0 / 6.0);
  EXPECT_THROW(compare(a, Mask(dims(3, 1, 1))), InvalidData);
}
