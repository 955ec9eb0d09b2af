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

// The scan's dense-row path (column sums, branch-free scores and counts) against the score
// written out from its definition, voxel by voxel: random masks from sparse to nearly full, so
// that both the dense and the sparse rows are taken, limits that fall exactly on a score (TP =
// score / 26) and between scores, anisotropic weights, and the lossless centres.
TEST(Skeleton, DenseRowScanEqualsTheScoreByDefinitionOnRandomMasks) {
  for (unsigned seed = 1; seed <= 6; ++seed)
    for (const double p : {0.25, 0.6, 0.9})
      for (const std::array<double, 3> sp : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{1, 1, 2.5}}) {
        Mask m = fixtures::random_mask(37, 23, 19, seed * 7 + unsigned(p * 10), p, seed % 3);
        m.geometry().spacing = sp;
        const ChamferField f = chamfer_field(m, ChamferWeights::for_spacing(sp));
        const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
        auto d = [&](int x, int y, int z) { return int(f.d[f.index(x, y, z)]); };
        for (const double tp : {0.0, 27.0 / 26.0, 1.3, 2.0, 54.0 / 26.0, 2.85}) {
          if (tp >= metric_of(f).max_thinness()) continue;
          for (const bool lossless : {false, true}) {
            if (lossless && !f.weights.is345()) continue;  // other masks add a safety net's centres
            const Skeleton s = extract_skeleton(f, ResolvedSkeleton(metric_of(f), tp, lossless, DistanceMethod::two_pass));
            std::vector<SkeletalVoxel> want;
            std::size_t objects = 0, tps = 0, cmbs = 0;
            for (int z = 1; z < Z - 1; ++z)
              for (int y = 1; y < Y - 1; ++y)
                for (int x = 1; x < X - 1; ++x) {
                  if (d(x, y, z) == 0) continue;
                  ++objects;
                  int sum = 0;
                  for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                      for (int dx = -1; dx <= 1; ++dx) sum += d(x + dx, y + dy, z + dz);
                  const int score = 27 * d(x, y, z) - sum;
                  const Index3 v{x + f.offset[0], y + f.offset[1], z + f.offset[2]};
                  const bool t = double(score) > 26.0 * tp, c = lossless && is_cmb(f, v[0], v[1], v[2]);
                  tps += t, cmbs += c;
                  if (t || c) want.push_back({v, double(d(x, y, z)), double(score), c});
                }
            const std::string at = "seed " + std::to_string(seed) + " p " + std::to_string(p) + " z spacing " +
                                   std::to_string(sp[2]) + " TP " + std::to_string(tp) + (lossless ? " lossless" : "");
            EXPECT_EQ(s.object_voxels, objects) << at;
            EXPECT_EQ(s.thinness_voxels, tps) << at;
            EXPECT_EQ(s.cmb_voxels, cmbs) << at;
            ASSERT_EQ(s.voxels.size(), want.size()) << at;
            for (std::size_t i = 0; i < want.size(); ++i) {
              EXPECT_EQ(s.voxels[i].voxel, want[i].voxel) << at;
              EXPECT_EQ(s.voxels[i].dt, want[i].dt) << at;
              EXPECT_EQ(s.voxels[i].score, want[i].score) << at;
              EXPECT_EQ(s.voxels[i].cmb, want[i].cmb) << at;
            }
          }
        }
      }
}
