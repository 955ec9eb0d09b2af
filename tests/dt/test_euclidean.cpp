// The exact Euclidean DT and the anisotropic chamfer metric: brute-force references on seeded
// random anisotropic volumes, hand-derived thinness landmarks, and lossless regrowth on every
// metric and spacing.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <memory>
#include <limits>
#include <tuple>

#include <tbb/global_control.h>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;
using voxrig::fixtures::random_mask;

namespace {

Mask with_spacing(Mask m, std::array<double, 3> s) {
  m.geometry().spacing = s;
  return m;
}

// min over background lattice points (the grid and a one-voxel pad around it) of the squared
// distance, by the same expression the EDT minimises.
double brute_edt2(const Mask& m, int i, int j, int k) {
  if (!m(i, j, k)) return 0;
  const auto s2 = squared_spacing(m.geometry().spacing);
  double best = std::numeric_limits<double>::infinity();
  for (int z = -1; z <= m.nz(); ++z)
    for (int y = -1; y <= m.ny(); ++y)
      for (int x = -1; x <= m.nx(); ++x) {
        if (m.contains(x, y, z) && m(x, y, z)) continue;
        best = std::min(best, squared_distance(s2, i - x, j - y, k - z));
      }
  return best;
}

const std::array<double, 3> kSpacings[] = {{1, 1, 1}, {0.957, 0.957, 1.5}, {1, 2, 0.7}, {0.3, 0.5, 2.5}};

}  // namespace

TEST(EuclideanDt, EqualsBruteForceOnRandomAnisotropicVolumes) {
  unsigned seed = 1;
  for (const auto& sp : kSpacings)
    for (int rep = 0; rep < 3; ++rep) {
      const Mask m = with_spacing(random_mask(13, 11, 9, seed++, 0.7, rep), sp);
      const EuclideanField f = euclidean_field(m);
      for (int k = 0; k < m.nz(); ++k)
        for (int j = 0; j < m.ny(); ++j)
          for (int i = 0; i < m.nx(); ++i)
            ASSERT_EQ(f.at2(i, j, k), brute_edt2(m, i, j, k)) << "spacing " << sp[0] << "," << sp[1] << "," << sp[2]
                                                              << " at " << i << "," << j << "," << k;
      const Grid<float> g = f.to_grid();
      EXPECT_NEAR(g(6, 5, 4), std::sqrt(brute_edt2(m, 6, 5, 4)), 1e-5);
    }
}

// The direct transform (float32 out, its own buffer as scratch) gives the field's values, rounded
// as to_grid() rounds them, bit for bit: on every spacing, on rows shorter and longer than its
// 16-column blocks, on a single row, a single column and a single plane, thread counts 1 and all.
TEST(EuclideanDt, DirectTransformEqualsTheFieldBitForBit) {
  const Index3 sizes[] = {{13, 11, 9}, {37, 5, 21}, {1, 17, 6}, {40, 1, 1}, {1, 1, 30}, {19, 23, 1}, {33, 18, 16}};
  unsigned seed = 500;
  for (int threads : {1, 0})
    for (const auto& sp : kSpacings)
      for (const Index3& n : sizes)
        for (double fill : {0.55, 0.9, 1.0}) {
          std::unique_ptr<tbb::global_control> one;
          if (threads == 1) one = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, 1);
          const unsigned s = seed++;
          const Mask m = with_spacing(random_mask(n[0], n[1], n[2], s, fill, int(s % 3)), sp);
          const Grid<float> direct = euclidean_distance(m);
          const Grid<float> field = euclidean_field(m).to_grid();
          ASSERT_EQ(direct.geometry(), m.geometry());
          for (std::size_t i = 0; i < m.size(); ++i)
            ASSERT_EQ(std::bit_cast<std::uint32_t>(direct.values()[i]), std::bit_cast<std::uint32_t>(field.values()[i]))
                << "voxel " << i << ", dims " << n[0] << "x" << n[1] << "x" << n[2] << ", spacing " << sp[0] << ","
                << sp[1] << "," << sp[2];
        }
}

TEST(EuclideanDt, SlabIsDistanceToTheNearerFaceInMm) {
  Mask m(dims(20, 20, 8));
  for (int k = 1; k <= 6; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 20; ++i) m(i, j, k) = 1;
  m.geometry().spacing = {0.5, 0.5, 1.5};
  const Grid<float> d = euclidean_distance(m);
  // Near the middle the nearest background is the z faces (1.5 mm a layer), not the x/y border.
  EXPECT_FLOAT_EQ(d(10, 10, 1), 1.5f);
  EXPECT_FLOAT_EQ(d(10, 10, 3), 4.5f);
  EXPECT_FLOAT_EQ(d(10, 10, 6), 1.5f);
  EXPECT_FLOAT_EQ(d(10, 10, 0), 0.0f);
  // At the grid's x border the outside counts as background: 0.5 mm.
  EXPECT_FLOAT_EQ(d(0, 10, 3), 0.5f);
  EXPECT_EQ(d.geometry(), m.geometry());
}

TEST(EuclideanDt, EmptyAndFullGrids) {
  const Mask empty(dims(5, 5, 5));
  EXPECT_TRUE(euclidean_field(empty).d2.empty());
  Mask full(dims(5, 5, 5), 1);
  const Grid<float> d = euclidean_distance(full);
  EXPECT_FLOAT_EQ(d(2, 2, 2), 3.0f);  // the outside is background
}

TEST(AnisotropicChamfer, TwoPassEqualsPeelAndBruteForce) {
  unsigned seed = 40;
  for (const auto& sp : kSpacings) {
    const auto w = ChamferWeights::for_spacing(sp);
    const ChamferDistanceTable table(w, {16, 16, 16});
    for (int rep = 0; rep < 3; ++rep) {
      const Mask m = with_spacing(random_mask(14, 12, 10, seed++, 0.75, rep), sp);
      const DistanceField a = chamfer_field(m, w, {.method = DistanceMethod::two_pass}).to_grid();
      const DistanceField b = chamfer_field(m, w, {.method = DistanceMethod::peel}).to_grid();
      ASSERT_EQ(a.values(), b.values());
      for (int k = 0; k < m.nz(); ++k)
        for (int j = 0; j < m.ny(); ++j)
          for (int i = 0; i < m.nx(); ++i) {
            if (!m(i, j, k)) {
              ASSERT_EQ(a(i, j, k), 0);
              continue;
            }
            int best = std::numeric_limits<int>::max();
            for (int z = -1; z <= m.nz(); ++z)
              for (int y = -1; y <= m.ny(); ++y)
                for (int x = -1; x <= m.nx(); ++x)
                  if (!m.contains(x, y, z) || !m(x, y, z)) best = std::min(best, table(i - x, j - y, k - z));
            ASSERT_EQ(a(i, j, k), best) << i << "," << j << "," << k;
          }
    }
  }
}

// Thinness landmarks of the Euclidean DT, derived by hand (spacing s along the slab's normal):
// even slab of 4 layers, mid-plane: 26*2s - (9*1 + 8*2 + 9*2)s = 9s; odd slab of 5 layers: 18s;
// square bar 5x5 (unit spacing), axis: 26*3 - (2*3 + 24*2) = 24; gradient region: 0.
TEST(EuclideanThinness, SlabBarAndGradientLandmarks) {
  auto slab = [](int t, double s) {
    Mask m(dims(30, 30, t + 2));
    for (int k = 1; k <= t; ++k)
      for (int j = 0; j < 30; ++j)
        for (int i = 0; i < 30; ++i) m(i, j, k) = 1;
    m.geometry().spacing = {1, 1, s};
    return m;
  };
  auto score_at = [](const Mask& m, Index3 v) {
    const Skeleton s = extract_skeleton(m, {.thinness = 0.0, .metric = MetricKind::euclidean});
    for (const auto& x : s.voxels)
      if (x.voxel == v) return x.score;
    return 0.0;
  };
  EXPECT_NEAR(score_at(slab(4, 1.0), {15, 15, 2}), 9.0, 1e-12);
  EXPECT_NEAR(score_at(slab(4, 0.4), {15, 15, 2}), 9 * 0.4, 1e-12);
  EXPECT_NEAR(score_at(slab(5, 1.0), {15, 15, 3}), 18.0, 1e-12);
  EXPECT_NEAR(score_at(slab(5, 0.4), {15, 15, 3}), 18 * 0.4, 1e-12);
  EXPECT_EQ(score_at(slab(10, 1.0), {15, 15, 2}), 0.0);  // not skeletal at TP 0: score 0
  Mask bar(dims(30, 9, 9));
  for (int k = 2; k <= 6; ++k)
    for (int j = 2; j <= 6; ++j)
      for (int i = 0; i < 30; ++i) bar(i, j, k) = 1;
  EXPECT_NEAR(score_at(bar, {15, 4, 4}), 24.0, 1e-12);
}

// The smallest ball: a centre and its 6 face neighbours. EDT(centre) = sqrt 2 (the nearest
// background is an edge neighbour), each face neighbour 1: score 26 sqrt 2 - 6.
TEST(EuclideanThinness, SmallBallCentreAndUpperBound) {
  Mask m(dims(5, 5, 5));
  m(2, 2, 2) = 1;
  m(1, 2, 2) = m(3, 2, 2) = m(2, 1, 2) = m(2, 3, 2) = m(2, 2, 1) = m(2, 2, 3) = 1;
  const Skeleton s = extract_skeleton(m, {.thinness = 1.0, .metric = MetricKind::euclidean});
  ASSERT_EQ(s.voxels.size(), 1u);
  EXPECT_NEAR(s.voxels[0].score, 26 * std::sqrt(2.0) - 6, 1e-12);
  const Metric e = Metric::for_grid(MetricKind::euclidean, m.geometry());
  EXPECT_NEAR(e.max_thinness(), (6 + 12 * std::sqrt(2.0) + 8 * std::sqrt(3.0)) / 26, 1e-12);
  EXPECT_NEAR(e.default_thinness(), 2.0 / 3, 1e-12);
  try {
    extract_skeleton(m, {.thinness = 1.5, .metric = MetricKind::euclidean});
    FAIL() << "TP above the bound must be refused";
  } catch (const InvalidArgument& err) {
    EXPECT_NE(std::string(err.what()).find("1.41"), std::string::npos) << err.what();
  }
}

// Lossless regrowth equals the object on every metric and spacing; so does the union of the
// balls of every object voxel.
TEST(Lossless, RegrowthIsExactOnEveryMetricAndSpacing) {
  unsigned seed = 100;
  for (const auto kind : {MetricKind::chamfer, MetricKind::euclidean})
    for (const auto& sp : kSpacings)
      for (int rep = 0; rep < 3; ++rep) {
        const Mask m = with_spacing(random_mask(24, 20, 18, seed++, 0.62, 1 + rep % 2), sp);
        const Skeleton s = extract_skeleton(m, {.thinness = 0.5, .lossless = true, .metric = kind});
        std::vector<Ball> balls;
        for (const auto& v : s.voxels) balls.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), v.dt});
        const Mask r = regrow(m.geometry(), balls, {.metric = s.metric});
        const Quality q = compare(m, r);
        EXPECT_EQ(q.missing, 0u) << s.metric.name() << " spacing " << sp[0] << "," << sp[1] << "," << sp[2];
        EXPECT_EQ(q.extra, 0u) << s.metric.name() << " spacing " << sp[0] << "," << sp[1] << "," << sp[2];
        EXPECT_LT(s.voxels.size(), s.object_voxels);
      }
}

TEST(Lossless, UnionOfAllObjectVoxelBallsIsTheObject) {
  unsigned seed = 200;
  for (const auto& sp : kSpacings) {
    const Mask m = with_spacing(random_mask(20, 18, 16, seed++, 0.65, 1), sp);
    const EuclideanField f = euclidean_field(m);
    std::vector<Ball> balls;
    for (int k = 0; k < m.nz(); ++k)
      for (int j = 0; j < m.ny(); ++j)
        for (int i = 0; i < m.nx(); ++i)
          if (m(i, j, k)) balls.push_back({Vec3(i, j, k), euclidean_radius(f.at2(i, j, k))});
    const Mask r = regrow(m.geometry(), balls, {.metric = Metric::for_grid(MetricKind::euclidean, m.geometry())});
    EXPECT_EQ(r.values(), m.values());
  }
}

// The Euclidean lossless skeleton, by its definition, on seeded random and fat volumes of every
// spacing: the medial axis and the thinness voxels, plus exactly the object voxels that none of
// their strict balls holds (tested here ball by ball). The safety net finds those through the
// axis' winners instead of filling every ball; a fat ball took seconds that way.
TEST(Lossless, EuclideanSafetyNetAddsExactlyTheVoxelsNoKeptBallHolds) {
  unsigned seed = 900;
  for (const auto& sp : kSpacings)
    for (int rep = 0; rep < 3; ++rep) {
      Mask m = with_spacing(random_mask(22, 19, 17, seed++, rep == 2 ? 0.95 : 0.66, 1 + rep % 2), sp);
      if (rep == 2)  // a fat ball, the case that was slow
        for (int k = 0; k < m.nz(); ++k)
          for (int j = 0; j < m.ny(); ++j)
            for (int i = 0; i < m.nx(); ++i) m(i, j, k) = (i - 11) * (i - 11) + (j - 9) * (j - 9) + (k - 8) * (k - 8) < 64;
      // A TP in mm that keeps some thinness voxels on every spacing (its range ends below the
      // mean neighbour step, 1.4 mm at the smallest spacing here).
      const Skeleton s = extract_skeleton(m, {.thinness = 0.2, .lossless = true, .metric = MetricKind::euclidean});
      const EuclideanField f = euclidean_field(m);
      const std::vector<std::uint8_t> axis = euclidean_medial_axis(f);
      const auto s2 = squared_spacing(sp);
      std::vector<const SkeletalVoxel*> base, added;
      for (const auto& v : s.voxels) {
        const bool on_axis = axis[f.index(v.voxel[0] - f.offset[0], v.voxel[1] - f.offset[1], v.voxel[2] - f.offset[2])] != 0;
        (on_axis || v.score > 26 * s.thinness ? base : added).push_back(&v);
      }
      auto held = [&](const std::vector<const SkeletalVoxel*>& balls, int i, int j, int k) {
        for (const SkeletalVoxel* c : balls)
          if (squared_distance(s2, i - c->voxel[0], j - c->voxel[1], k - c->voxel[2]) < c->dt * c->dt) return true;
        return false;
      };
      std::size_t want = 0;
      for (int k = 0; k < m.nz(); ++k)
        for (int j = 0; j < m.ny(); ++j)
          for (int i = 0; i < m.nx(); ++i) {
            if (!m(i, j, k)) continue;
            ASSERT_TRUE(held(base, i, j, k) || held(added, i, j, k)) << "object voxel " << i << "," << j << "," << k << " uncovered";
            want += !held(base, i, j, k);
          }
      EXPECT_EQ(added.size(), want);  // each added voxel is one no kept ball held, and all of them
      for (const SkeletalVoxel* v : added) EXPECT_FALSE(held(base, v->voxel[0], v->voxel[1], v->voxel[2]));
    }
}

// The same shape voxelised at 1 mm and at 1x1x2 mm: every world position of the coarse
// skeleton lies within one coarse voxel of the fine skeleton.
TEST(Resampling, SkeletonsAgreeInWorldCoordinates) {
  auto capsule = [](std::array<double, 3> sp) {
    const int nx = int(60 / sp[0]), ny = int(30 / sp[1]), nz = int(30 / sp[2]);
    Mask m(dims(nx, ny, nz));
    m.geometry().spacing = sp;
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const double x = i * sp[0], y = j * sp[1] - 15, z = k * sp[2] - 15;
          const double cx = std::clamp(x, 15.0, 45.0);
          m(i, j, k) = (x - cx) * (x - cx) + y * y + z * z < 8.0 * 8.0;
        }
    m.geometry().origin = {0, -15, -15};
    return m;
  };
  for (const auto kind : {MetricKind::euclidean, MetricKind::chamfer}) {
    const Mask fine = capsule({1, 1, 1}), coarse = capsule({1, 1, 2});
    const double tp_fine = kind == MetricKind::euclidean ? 0.9 : 2.6, tp_coarse = kind == MetricKind::euclidean ? 0.9 : 2.6;
    const Skeleton a = extract_skeleton(fine, {.thinness = tp_fine, .metric = kind});
    const Skeleton b = extract_skeleton(coarse, {.thinness = tp_coarse, .metric = kind});
    ASSERT_FALSE(a.voxels.empty());
    ASSERT_FALSE(b.voxels.empty());
    for (const auto& v : b.voxels) {
      const Vec3 w = coarse.geometry().index_to_world(Vec3(v.voxel[0], v.voxel[1], v.voxel[2]));
      double best = 1e9;
      for (const auto& u : a.voxels)
        best = std::min(best, (fine.geometry().index_to_world(Vec3(u.voxel[0], u.voxel[1], u.voxel[2])) - w).norm());
      EXPECT_LE(best, 2.0) << "coarse skeletal voxel at " << w.transpose();
    }
  }
}

TEST(EuclideanTree, WeightsAreInMmAndTheRootIsTheDeepestVoxel) {
  Mask m(dims(40, 16, 12));
  for (int k = 2; k < 10; ++k)
    for (int j = 2; j < 14; ++j)
      for (int i = 2; i < 38; ++i) m(i, j, k) = 1;
  m.geometry().spacing = {0.5, 0.5, 1.0};
  const Skeleton s = extract_skeleton(m, {.metric = MetricKind::euclidean});
  const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9});
  EXPECT_EQ(t.metric.kind, MetricKind::euclidean);
  double dmax = 0;
  for (const auto& v : s.voxels) dmax = std::max(dmax, v.dt);
  EXPECT_EQ(t.nodes[std::size_t(t.root)].dt, dmax);
  const MstPoints p = mst_points(s);
  EXPECT_EQ(p.dt_length, 1.0);
  EXPECT_DOUBLE_EQ(p.position[0].x(), s.voxels[0].voxel[0] * 0.5);
}

// Dense lossless skeletons on anisotropic grids (where the short-range Kruskal phase does most of
// the work) give exactly Prim's tree on the complete graph.
TEST(EuclideanTree, DenseAnisotropicSkeletonTreeEqualsPrim) {
  unsigned seed = 300;
  for (const auto kind : {MetricKind::chamfer, MetricKind::euclidean})
    for (const auto& sp : kSpacings) {
      const Mask m = with_spacing(random_mask(18, 16, 14, seed++, 0.6, 1), sp);
      const Skeleton s = extract_skeleton(m, {.thinness = 0.3, .lossless = true, .metric = kind});
      const MstPoints p = mst_points(s);
      ASSERT_GT(p.position.size(), 200u);
      for (double alpha : {0.5, 0.9, 1.0}) {
        const auto fast = minimum_spanning_forest(p, alpha);
        const auto ref = prim_complete_graph(p, alpha);
        ASSERT_EQ(fast.size(), ref.size());
        for (std::size_t e = 0; e < ref.size(); ++e) {
          EXPECT_EQ(fast[e].u, ref[e].u);
          EXPECT_EQ(fast[e].v, ref[e].v);
        }
      }
    }
}

// The same skeleton, tree, regrowth and grey values for 1 and 2 threads, on both metrics and an
// anisotropic grid (every parallel step owns its slabs or merges in a fixed order).
TEST(Determinism, IdenticalForOneAndTwoThreads) {
  const Mask m = with_spacing(random_mask(40, 36, 30, 77, 0.62, 2), {0.957, 0.957, 1.5});
  for (const auto kind : {MetricKind::chamfer, MetricKind::euclidean}) {
    auto run = [&](int threads) {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
      const Skeleton s = extract_skeleton(m, {.thinness = 0.4, .lossless = true, .metric = kind});
      const SkeletonTree t = build_skeleton_tree(s);
      return std::make_tuple(s, t, reconstruct(t), euclidean_distance(m));
    };
    const auto [s1, t1, r1, e1] = run(1);
    const auto [s2, t2, r2, e2] = run(2);
    ASSERT_EQ(s1.voxels.size(), s2.voxels.size());
    for (std::size_t i = 0; i < s1.voxels.size(); ++i) {
      EXPECT_EQ(s1.voxels[i].voxel, s2.voxels[i].voxel);
      EXPECT_EQ(s1.voxels[i].dt, s2.voxels[i].dt);
    }
    ASSERT_EQ(t1.nodes.size(), t2.nodes.size());
    for (std::size_t i = 0; i < t1.nodes.size(); ++i) {
      EXPECT_EQ(t1.nodes[i].voxel, t2.nodes[i].voxel);
      EXPECT_EQ(t1.nodes[i].parent, t2.nodes[i].parent);
    }
    EXPECT_EQ(t1.total_weight, t2.total_weight);
    EXPECT_EQ(r1.values(), r2.values());
    EXPECT_EQ(e1.values(), e2.values());
  }
}
