#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/dt/chamfer345.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;

namespace {
DistanceField dt(const Mask& m, DistanceMethod method) { return chamfer345(m, {.method = method}); }

void expect_equal(const DistanceField& a, const Grid<int>& b) {
  ASSERT_EQ(a.dims(), b.dims());
  for (int k = 0; k < a.nz(); ++k)
    for (int j = 0; j < a.ny(); ++j)
      for (int i = 0; i < a.nx(); ++i)
        ASSERT_EQ(int(a(i, j, k)), b(i, j, k)) << "at " << i << "," << j << "," << k;
}
}  // namespace

TEST(N345, NormFormula) {
  EXPECT_EQ(n345(1, 0, 0), 3);
  EXPECT_EQ(n345(1, 1, 0), 4);
  EXPECT_EQ(n345(1, -1, 1), 5);
  EXPECT_EQ(n345(3, 2, 1), 5 * 1 + 4 * 1 + 3 * 1);
  EXPECT_EQ(n345(-7, 0, 2), 3 * 7 + 2);
  EXPECT_DOUBLE_EQ(n345(0.5, 0.25, -0.25), 3 * 0.5 + 0.25 + 0.25);
}

TEST(Chamfer345, SingleVoxelIsThree) {
  for (auto method : {DistanceMethod::two_pass, DistanceMethod::peel}) {
    Mask m(dims(5, 5, 5));
    m(2, 2, 2) = 1;
    const auto d = dt(m, method);
    EXPECT_EQ(d(2, 2, 2), 3);
    EXPECT_EQ(d(1, 2, 2), 0);
  }
}

TEST(Chamfer345, FaceEdgeVertexBoundaries) {
  // A full 5^3 cube inside a 7^3 grid: face-adjacent to background -> 3; the centre is two face
  // steps plus one from the boundary layer: 9.
  for (auto method : {DistanceMethod::two_pass, DistanceMethod::peel}) {
    Mask m(dims(7, 7, 7));
    for (int k = 1; k < 6; ++k)
      for (int j = 1; j < 6; ++j)
        for (int i = 1; i < 6; ++i) m(i, j, k) = 1;
    const auto d = dt(m, method);
    EXPECT_EQ(d(1, 1, 1), 3);
    EXPECT_EQ(d(2, 2, 2), 6);
    EXPECT_EQ(d(3, 3, 3), 9);
    EXPECT_EQ(d(3, 3, 1), 3);
  }
}

TEST(Chamfer345, OnlyEdgeOrVertexBackground) {
  // A full 3^3 grid with one background voxel removed in a corner of a 3^3 box: the centre sees
  // that background only through a vertex -> 5... but the grid border is background too, so use
  // a larger block where the only nearby background is the hole.
  Mask m(dims(9, 9, 9), 1);
  m(4, 4, 4) = 0;
  auto d = dt(m, DistanceMethod::two_pass);
  EXPECT_EQ(d(5, 4, 4), 3);
  EXPECT_EQ(d(5, 5, 4), 4);
  EXPECT_EQ(d(5, 5, 5), 5);
  EXPECT_EQ(d(6, 4, 4), 6);
  EXPECT_EQ(d(6, 5, 4), 7);
}

TEST(Chamfer345, OutsideTheGridIsBackground) {
  for (auto method : {DistanceMethod::two_pass, DistanceMethod::peel}) {
    Mask m(dims(4, 4, 4), 1);
    const auto d = dt(m, method);
    EXPECT_EQ(d(0, 0, 0), 3);
    EXPECT_EQ(d(1, 1, 1), 6);
    EXPECT_EQ(d(1, 2, 1), 6);
  }
}

TEST(Chamfer345, EmptyObjectGivesZeros) {
  Mask m(dims(4, 3, 2));
  const auto d = dt(m, DistanceMethod::two_pass);
  for (auto v : d.values()) EXPECT_EQ(v, 0);
  EXPECT_TRUE(chamfer345_field(m).d.empty());
}

TEST(Chamfer345, MatchesDefinitionOnRandomVolumes) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Mask m = fixtures::random_mask(11 + seed, 9, 10, seed, 0.7);
    const auto ref = fixtures::brute_force_dt(m);
    SCOPED_TRACE(seed);
    expect_equal(dt(m, DistanceMethod::two_pass), ref);
    expect_equal(dt(m, DistanceMethod::peel), ref);
  }
}

TEST(Chamfer345, PeelEqualsTwoPassOnRandomVolumes) {
  for (unsigned seed = 10; seed < 16; ++seed) {
    const Mask m = fixtures::random_mask(48, 40, 36, seed, 0.65, 2);
    const auto a = dt(m, DistanceMethod::two_pass);
    const auto b = dt(m, DistanceMethod::peel);
    ASSERT_EQ(a.values(), b.values()) << "seed " << seed;
  }
}

TEST(Chamfer345, BallIsExactAgainstDefinition) {
  const Mask m = fixtures::ball_mask(21, 9.2);
  expect_equal(dt(m, DistanceMethod::two_pass), fixtures::brute_force_dt(m));
}

TEST(Chamfer345, FieldAccessMatchesFullGrid) {
  const Mask m = fixtures::random_mask(20, 18, 16, 99, 0.6);
  const ChamferField f = chamfer345_field(m);
  const DistanceField full = chamfer345(m);
  for (int k = -1; k <= m.nz(); ++k)
    for (int j = -1; j <= m.ny(); ++j)
      for (int i = -1; i <= m.nx(); ++i) ASSERT_EQ(f.at(i, j, k), full.at_or(i, j, k, 0));
}

TEST(Chamfer345, GeometryIsKept) {
  Mask m(dims(5, 6, 7));
  m.geometry().spacing = {0.5, 0.7, 2.0};
  m.geometry().origin = {1, 2, 3};
  m(2, 2, 2) = 1;
  EXPECT_EQ(chamfer345(m).geometry(), m.geometry());
}
