#include <gtest/gtest.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;

namespace {
// A slab of the given thickness along z, wide in x and y; score at the middle of the grid.
Grid<std::int32_t> slab_score(int thickness) {
  Mask m(dims(24, 24, thickness + 2));
  for (int k = 1; k <= thickness; ++k)
    for (int j = 0; j < 24; ++j)
      for (int i = 0; i < 24; ++i) m(i, j, k) = 1;
  return thinness_score(chamfer345_field(m));
}

// The strict chamfer ball of radius r about c.
Mask chamfer_ball(int n, int r) {
  Mask m(dims(n, n, n));
  const int c = n / 2;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) m(i, j, k) = n345(i - c, j - c, k - c) < r;
  return m;
}

std::vector<Ball> balls(const Skeleton& s) {
  std::vector<Ball> b;
  for (const auto& v : s.voxels) b.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), double(v.dt)});
  return b;
}
}  // namespace

TEST(ThinnessScore, GradientRegionIsZero) {
  const auto s = slab_score(10);
  EXPECT_EQ(s(12, 12, 2), 0);  // DT 6 between layers of 3 and 9
}

TEST(ThinnessScore, EvenSlabMidPlaneIs27) { EXPECT_EQ(slab_score(4)(12, 12, 2), 27); }

TEST(ThinnessScore, OddSlabMidPlaneIs54) { EXPECT_EQ(slab_score(5)(12, 12, 3), 54); }

TEST(ThinnessScore, SquareBarAxisIs72) {
  Mask m(dims(30, 9, 9));
  for (int k = 2; k <= 6; ++k)
    for (int j = 2; j <= 6; ++j)
      for (int i = 0; i < 30; ++i) m(i, j, k) = 1;
  EXPECT_EQ(thinness_score(chamfer345_field(m))(15, 4, 4), 72);
}

TEST(ThinnessScore, BallCentreIs106) {
  const Mask m = chamfer_ball(31, 40);
  EXPECT_EQ(thinness_score(chamfer345_field(m))(15, 15, 15), 106);
}

TEST(Skeleton, ThinnessSelectsByScore) {
  const Mask slab4 = [] {
    Mask m(dims(24, 24, 6));
    for (int k = 1; k <= 4; ++k)
      for (int j = 0; j < 24; ++j)
        for (int i = 0; i < 24; ++i) m(i, j, k) = 1;
    return m;
  }();
  // 27/26 = 1.038: kept at TP 1.0, dropped at TP 1.05.
  auto has_mid = [&](double tp) {
    const Skeleton s = extract_skeleton(slab4, {.thinness = tp});
    for (const auto& v : s.voxels)
      if (v.voxel == Index3{12, 12, 2}) return true;
    return false;
  };
  EXPECT_TRUE(has_mid(1.0));
  EXPECT_FALSE(has_mid(1.05));
}

TEST(Skeleton, BallCentreSurvivesUpToTheLimit) {
  const Mask m = chamfer_ball(31, 40);
  const Skeleton s = extract_skeleton(m, {.thinness = 4.07});
  ASSERT_EQ(s.voxels.size(), 1u);
  EXPECT_EQ(s.voxels[0].voxel, (Index3{15, 15, 15}));
  EXPECT_EQ(s.voxels[0].score, 106);
}

TEST(Skeleton, RejectsThinnessOutsideRange) {
  const Mask m = chamfer_ball(11, 12);
  EXPECT_THROW(extract_skeleton(m, {.thinness = -0.1}), InvalidArgument);
  EXPECT_THROW(extract_skeleton(m, {.thinness = 106.0 / 26.0}), InvalidArgument);
  EXPECT_THROW(extract_skeleton(m, {.thinness = std::nan("")}), InvalidArgument);
  EXPECT_NO_THROW(extract_skeleton(m, {.thinness = 0.0}));
}

TEST(Skeleton, RasterOrderAndCounts) {
  const Mask m = fixtures::random_mask(30, 25, 20, 5, 0.65, 2);
  const Skeleton s = extract_skeleton(m, {.thinness = 1.0});
  EXPECT_EQ(s.object_voxels, count_nonzero(m));
  EXPECT_EQ(s.thinness_voxels, s.voxels.size());
  for (std::size_t i = 1; i < s.voxels.size(); ++i) {
    const auto& a = s.voxels[i - 1].voxel;
    const auto& b = s.voxels[i].voxel;
    EXPECT_TRUE(std::tie(a[2], a[1], a[0]) < std::tie(b[2], b[1], b[0]));
  }
}

TEST(Skeleton, TpRegrowthStaysInsideObject) {
  const Insect in = generate_insect();
  for (double tp : {0.0, 1.0, 2.0, 2.6, 2.85}) {
    const Skeleton s = extract_skeleton(in.mask, {.thinness = tp});
    const Mask r = regrow(in.mask.geometry(), balls(s));
    const Quality q = compare(in.mask, r);
    EXPECT_EQ(q.extra, 0u) << "TP " << tp;
    EXPECT_GT(q.rebuilt, 0u);
  }
}

TEST(Skeleton, LosslessRegrowthIsExact) {
  std::vector<Mask> cases{generate_insect().mask, generate_ellipsoid(), chamfer_ball(25, 31)};
  for (unsigned seed = 1; seed <= 4; ++seed) cases.push_back(fixtures::random_mask(28, 26, 24, seed, 0.62, 2));
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const Skeleton s = extract_skeleton(cases[c], {.thinness = 2.85, .lossless = true});
    const Quality q = compare(cases[c], regrow(cases[c].geometry(), balls(s)));
    EXPECT_EQ(q.missing, 0u) << "case " << c;
    EXPECT_EQ(q.extra, 0u) << "case " << c;
    EXPECT_GE(s.voxels.size(), s.cmb_voxels);
    EXPECT_LT(s.voxels.size(), s.object_voxels);
  }
}

// Brute force: p is a CMB iff its strict ball lies in no other object voxel's ball.
TEST(Skeleton, CmbLookupTableMatchesBruteForceOnBalls) {
  for (double r : {3.0, 4.5, 5.2, 6.9}) {
    const Mask m = fixtures::ball_mask(17, r);
    const ChamferField f = chamfer345_field(m);
    std::vector<Index3> obj;
    for (int k = 0; k < m.nz(); ++k)
      for (int j = 0; j < m.ny(); ++j)
        for (int i = 0; i < m.nx(); ++i)
          if (m(i, j, k)) obj.push_back({i, j, k});
    auto ball_of = [&](const Index3& p) {
      std::vector<Index3> b;
      const int d = f.at(p[0], p[1], p[2]);
      const int e = d / 3 + 1;
      for (int z = -e; z <= e; ++z)
        for (int y = -e; y <= e; ++y)
          for (int x = -e; x <= e; ++x)
            if (n345(x, y, z) < d) b.push_back({p[0] + x, p[1] + y, p[2] + z});
      return b;
    };
    int disagreements = 0;
    for (const auto& p : obj) {
      const auto bp = ball_of(p);
      bool maximal = true;
      for (const auto& q : obj) {
        if (q == p) continue;
        const int dq = f.at(q[0], q[1], q[2]);
        bool inside = true;
        for (const auto& x : bp)
          if (n345(x[0] - q[0], x[1] - q[1], x[2] - q[2]) >= dq) {
            inside = false;
            break;
          }
        if (inside) {
          maximal = false;
          break;
        }
      }
      const bool lut = is_cmb(f, p[0], p[1], p[2]);
      // The local test never drops a true CMB ...
      ASSERT_TRUE(!maximal || lut) << "r " << r << " at " << p[0] << "," << p[1] << "," << p[2];
      disagreements += lut != maximal;
    }
    // ... and on balls it is exact.
    EXPECT_EQ(disagreements, 0) << "r " << r;
  }
}
