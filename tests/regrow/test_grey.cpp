// Grey-value regrowth: identity exactness, rigid motions, forward against inverse, bad grids.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
using fixtures::dims;
using Eigen::Quaterniond;

namespace {

// A grey volume: random int16 values inside a smooth random object, 0 outside.
Grid<std::int16_t> grey_object(int n, unsigned seed, std::array<double, 3> spacing = {1, 1, 1}) {
  Mask m = fixtures::random_mask(n, n - 2, n - 4, seed, 0.64, 2);
  Grid<std::int16_t> g(m.geometry(), 0);
  g.geometry().spacing = spacing;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> u(-1000, 2000);
  for (std::size_t i = 0; i < g.size(); ++i)
    if (m.data()[i]) g.data()[i] = std::int16_t(u(rng) | 1);  // never 0 inside
  return g;
}

// The bar's tree with the half beyond x = 32 bent by 37 degrees about z (about the joint at
// (32, 20, 12)).
SkeletonTree bent_bar(SkeletonTree t) {
  const Quaterniond q(Eigen::AngleAxisd(37 * M_PI / 180, Vec3::UnitZ()));
  const Vec3 J(32, 20, 12);
  for (auto& n : t.nodes)
    if (n.voxel[0] > 32) {
      n.position = J + q * (Vec3(n.voxel[0], n.voxel[1], n.voxel[2]) - J);
      n.rotation = q;
    }
  return t;
}

SkeletonTree lossless_tree(const Grid<std::int16_t>& g, MetricKind metric) {
  const Mask m = segment(AnyGrid(g), SegmentRule::threshold(1));
  Mask obj = m;
  for (std::size_t i = 0; i < g.size(); ++i) obj.data()[i] = g.data()[i] != 0;
  return build_skeleton_tree(extract_skeleton(obj, {.thinness = 1.0, .lossless = true, .metric = metric}));
}

}  // namespace

TEST(GreyValues, InverseAtIdentityReproducesTheRestVolumeExactly) {
  for (const auto metric : {MetricKind::chamfer, MetricKind::euclidean})
    for (const auto& sp : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{0.957, 0.957, 1.5}}) {
      const auto g = grey_object(22, 3, sp);
      const SkeletonTree t = lossless_tree(g, metric);
      const AnyGrid out = regrow_values(t, AnyGrid(g), {.background = 0});
      ASSERT_EQ(type_of(out), VoxelType::i16);
      EXPECT_EQ(std::get<Grid<std::int16_t>>(out).values(), g.values()) << t.metric.name();
      // The paper's forward mapping is exact too when nothing moves.
      const AnyGrid fwd = regrow_values(t, AnyGrid(g), {.mapping = ValueMapping::forward});
      EXPECT_EQ(std::get<Grid<std::int16_t>>(fwd).values(), g.values()) << t.metric.name();
    }
}

TEST(GreyValues, BackgroundFillsOutsideTheObject) {
  const auto g = grey_object(18, 5);
  SkeletonTree t = lossless_tree(g, MetricKind::chamfer);
  const Grid<std::int16_t> out = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {.background = -1024}));
  for (std::size_t i = 0; i < g.size(); ++i) EXPECT_EQ(out.data()[i], g.data()[i] ? g.data()[i] : -1024);
}

// A quarter turn of the whole object about z: the inverse map samples lattice points, so the
// posed volume is the rest volume turned, voxel for voxel.
TEST(GreyValues, QuarterTurnMovesValuesWithTheObject) {
  Grid<std::int16_t> g(dims(21, 21, 9), 0);
  for (int k = 2; k < 7; ++k)
    for (int j = 5; j < 16; ++j)
      for (int i = 3; i < 18; ++i) g(i, j, k) = std::int16_t(100 * i + 7 * j + k);
  SkeletonTree t = lossless_tree(g, MetricKind::chamfer);
  // Rotate every node by 90 degrees about z through the grid centre (10, 10).
  const Quaterniond q(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()));
  const Vec3 c(10, 10, 0);
  for (auto& n : t.nodes) {
    const Vec3 p(n.voxel[0], n.voxel[1], n.voxel[2]);
    n.position = c + q * (p - c);
    n.rotation = q;
  }
  const Grid<std::int16_t> out = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {}));
  // Turned by +90 deg: (i, j) -> (c - (j - c), c + (i - c)).
  int checked = 0;
  for (int k = 0; k < 9; ++k)
    for (int j = 0; j < 21; ++j)
      for (int i = 0; i < 21; ++i) {
        const int si = 10 + (j - 10), sj = 10 - (i - 10);  // the rest voxel that lands on (i, j)
        const std::int16_t want = g.contains(si, sj, k) ? g(si, sj, k) : 0;
        ASSERT_EQ(out(i, j, k), want) << i << "," << j << "," << k;
        checked += want != 0;
      }
  EXPECT_GT(checked, 400);
}

// A bent limb: the forward mapping leaves holes (posed voxels nothing lands on) where the
// inverse mapping fills every voxel of the posed object.
TEST(GreyValues, ForwardLeavesHolesInverseDoesNot) {
  Grid<std::int16_t> g(dims(64, 40, 24), 0);
  for (int k = 8; k < 16; ++k)
    for (int j = 16; j < 24; ++j)
      for (int i = 4; i < 60; ++i) g(i, j, k) = std::int16_t(10 + i);
  Mask obj(g.geometry(), 0);
  for (std::size_t i = 0; i < g.size(); ++i) obj.data()[i] = g.data()[i] != 0;
  const SkeletonTree rest = build_skeleton_tree(extract_skeleton(obj, {.thinness = 1.0, .lossless = true}));
  const SkeletonTree t = bent_bar(rest);
  const Mask posed = reconstruct(t);
  const auto inv = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {}));
  const auto fwd = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {.mapping = ValueMapping::forward}));
  std::size_t holes_inv = 0, holes_fwd = 0, outside_inv = 0;
  for (std::size_t i = 0; i < posed.size(); ++i) {
    if (posed.data()[i]) {
      holes_inv += inv.data()[i] == 0;
      holes_fwd += fwd.data()[i] == 0;
    } else {
      outside_inv += inv.data()[i] != 0;
    }
  }
  EXPECT_EQ(outside_inv, 0u);
  EXPECT_EQ(holes_inv, 0u);
  EXPECT_GT(holes_fwd, 20u);
  // The unmoved half keeps its values under both mappings.
  EXPECT_EQ(inv(10, 20, 12), g(10, 20, 12));
  EXPECT_EQ(fwd(10, 20, 12), g(10, 20, 12));
}

TEST(GreyValues, RotationsSurviveTheTreeFile) {
  SkeletonTree t = fixtures::chain(5);
  t.nodes[3].rotation = Quaterniond(Eigen::AngleAxisd(0.3, Vec3(0, 0.6, 0.8)));
  const SkeletonTree r = tree_from_json(tree_to_json(t));
  EXPECT_TRUE(r.nodes[3].rotation.isApprox(t.nodes[3].rotation, 1e-15));
  EXPECT_EQ(r.nodes[2].rotation.w(), 1.0);
}

TEST(GreyValues, ARestVolumeOnAnotherGridIsRefused) {
  const auto g = grey_object(16, 9);
  const SkeletonTree t = lossless_tree(g, MetricKind::chamfer);
  EXPECT_THROW(regrow_values(t, AnyGrid(Grid<std::int16_t>(dims(16, 14, 13))), {}), InvalidData);
  Grid<std::int16_t> moved = g;
  moved.geometry().origin = {5, 0, 0};
  EXPECT_THROW(regrow_values(t, AnyGrid(moved), {}), InvalidData);
}

TEST(GreyValues, PosedTreeFromAPoseCarriesRotations) {
  const SkeletonTree t = fixtures::chain(21);
  Pose p;
  p.rotations.push_back({{10, "t"}, std::nullopt, Quaterniond(Eigen::AngleAxisd(M_PI / 4, Vec3::UnitZ()))});
  const SkeletonTree q = apply_pose(t, p);
  EXPECT_EQ(q.nodes[5].rotation.w(), 1.0);
  EXPECT_NEAR(q.nodes[15].rotation.angularDistance(Quaterniond(Eigen::AngleAxisd(M_PI / 4, Vec3::UnitZ()))), 0, 1e-12);
}

namespace {

// A label map of stripes: labels 3, 8, 13, ... along x inside a bar, 0 outside.
Grid<std::uint16_t> striped_bar() {
  Grid<std::uint16_t> g(dims(64, 40, 24), 0);
  for (int k = 8; k < 16; ++k)
    for (int j = 16; j < 24; ++j)
      for (int i = 4; i < 60; ++i) g(i, j, k) = std::uint16_t(3 + 5 * (i / 5));
  return g;
}

}  // namespace

TEST(GreyValues, LabelsAtIdentityFromALosslessTreeGiveTheLabelMapBack) {
  const auto g = striped_bar();
  Mask obj(g.geometry(), 0);
  for (std::size_t i = 0; i < g.size(); ++i) obj.data()[i] = g.data()[i] != 0;
  for (const auto metric : {MetricKind::chamfer, MetricKind::euclidean}) {
    const SkeletonTree t = build_skeleton_tree(extract_skeleton(obj, {.thinness = 1.0, .lossless = true, .metric = metric}));
    const auto out = std::get<Grid<std::uint16_t>>(regrow_values(t, AnyGrid(g), {.labels = true}));
    EXPECT_EQ(out.values(), g.values()) << t.metric.name();
  }
}

// Trilinear sampling blends neighbouring labels into values the map never held; the label mode
// never does, and every label still visible keeps its place.
TEST(GreyValues, PosedLabelsAreLabelsOfTheInput) {
  const auto g = striped_bar();
  Mask obj(g.geometry(), 0);
  for (std::size_t i = 0; i < g.size(); ++i) obj.data()[i] = g.data()[i] != 0;
  const SkeletonTree t = bent_bar(build_skeleton_tree(extract_skeleton(obj, {.thinness = 1.0, .lossless = true})));
  std::set<std::uint16_t> input(g.data(), g.data() + g.size());
  const auto lab = std::get<Grid<std::uint16_t>>(regrow_values(t, AnyGrid(g), {.labels = true}));
  const auto blend = std::get<Grid<std::uint16_t>>(regrow_values(t, AnyGrid(g), {}));
  std::set<std::uint16_t> got(lab.data(), lab.data() + lab.size()), blended(blend.data(), blend.data() + blend.size());
  for (auto v : got) EXPECT_TRUE(input.count(v)) << "label " << v << " was not in the input";
  EXPECT_EQ(got, input);  // every stripe is still visible
  std::size_t foreign = 0;
  for (auto v : blended) foreign += !input.count(v);
  EXPECT_GT(foreign, 0u);  // what the label mode prevents
  // The unmoved half is the input, voxel for voxel.
  for (int k = 0; k < 24; ++k)
    for (int j = 0; j < 40; ++j)
      for (int i = 0; i < 28; ++i) ASSERT_EQ(lab(i, j, k), g(i, j, k)) << i << "," << j << "," << k;
  EXPECT_THROW(regrow_values(t, AnyGrid(g), {.mapping = ValueMapping::forward, .labels = true}), InvalidArgument);
}

// A preview at level 2 or 4 is the full-resolution posed object and values at every level-th
// voxel, exactly, on a grid with level times the spacing (isotropic and anisotropic, chamfer and
// Euclidean), and a rest object computed once gives the same values as one computed per call.
TEST(GreyValues, PreviewLevelsAreTheFullRegrowthAtEveryLevelthVoxel) {
  for (const auto spacing : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{0.8, 0.8, 1.3}})
    for (const auto metric : {MetricKind::chamfer, MetricKind::euclidean}) {
      const auto g = grey_object(40, 11, spacing);
      const SkeletonTree rest = lossless_tree(g, metric);
      const SkeletonTree t = bent_bar(rest);
      const Mask ro = rest_object(rest);
      const auto full = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {}));
      const auto cached = std::get<Grid<std::int16_t>>(regrow_values(t, AnyGrid(g), {.rest_object = &ro}));
      EXPECT_EQ(full.values(), cached.values());
      const Mask full_mask = reconstruct(t);
      for (int L : {2, 4}) {
        Mask obj;
        const auto prev = std::get<Grid<std::int16_t>>(
            regrow_values(t, AnyGrid(g), {.regrow = {.level = L}, .rest_object = &ro}, null_progress(), &obj));
        const Mask coarse = reconstruct(t, {.level = L});
        ASSERT_EQ(prev.geometry(), coarse_geometry(g.geometry(), L));
        EXPECT_EQ(prev.nx(), (40 + L - 1) / L);
        EXPECT_DOUBLE_EQ(prev.geometry().spacing[2], spacing[2] * L);
        std::size_t inside = 0;
        for (int k = 0; k < prev.nz(); ++k)
          for (int j = 0; j < prev.ny(); ++j)
            for (int i = 0; i < prev.nx(); ++i) {
              ASSERT_EQ(coarse(i, j, k), full_mask(L * i, L * j, L * k)) << L << ": " << i << "," << j << "," << k;
              ASSERT_EQ(obj(i, j, k), coarse(i, j, k));
              ASSERT_EQ(prev(i, j, k), full(L * i, L * j, L * k)) << L << ": " << i << "," << j << "," << k;
              inside += coarse(i, j, k);
            }
        EXPECT_GT(inside, 20u);
      }
    }
  const auto g = grey_object(20, 3);
  const SkeletonTree t = lossless_tree(g, MetricKind::chamfer);
  EXPECT_THROW(regrow_values(t, AnyGrid(g), {.mapping = ValueMapping::forward, .regrow = {.level = 2}}), InvalidArgument);
  EXPECT_THROW(reconstruct(t, {.level = 0}), InvalidArgument);
  const Mask wrong(dims(5, 5, 5), 0);
  EXPECT_THROW(regrow_values(t, AnyGrid(g), {.rest_object = &wrong}), InvalidArgument);
}
