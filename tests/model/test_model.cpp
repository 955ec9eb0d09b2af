#include <gtest/gtest.h>

#include <random>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/model/model.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;

namespace {

ModelSkeleton two_nodes(Vec3 a, double ra, Vec3 b, double rb, Index3 dims = {40, 30, 30}) {
  ModelSkeleton m;
  m.grid.dims = dims;
  m.nodes = {{"a", a, ra}, {"b", b, rb}};
  m.edges = {{0, 1}};
  return m;
}

// Inside by the definitions: the squared distance to the segment (capsules, the analytic
// voxelisation), or r(t) - |q - c(t)| maximised numerically over t (cones: a concave function,
// so a ternary search converges to its maximum).
bool capsule_inside(const Vec3& q, const Vec3& a, const Vec3& b, double r) {
  const Vec3 d = b - a;
  const double t = std::clamp((q - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (q - a - t * d).squaredNorm() < r * r;
}
double cone_margin(const Vec3& q, const Vec3& a, double ra, const Vec3& b, double rb) {
  auto f = [&](double t) { return ra + t * (rb - ra) - (q - a - t * (b - a)).norm(); };
  double lo = 0, hi = 1;
  for (int it = 0; it < 200; ++it) {
    const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
    if (f(m1) < f(m2)) lo = m1;
    else hi = m2;
  }
  return std::max({f(0), f(1), f((lo + hi) / 2)});
}

}  // namespace

TEST(Model, TwoNodeCapsuleEqualsItsAnalyticVoxelisation) {
  for (const double r : {3.0, 4.5, 6.0, 7.25}) {
    const Vec3 a(8, 10.5, 12), b(31, 17, 15.25);
    const Mask m = model_volume(two_nodes(a, r, b, r));
    std::size_t n = 0;
    for (int k = 0; k < 30; ++k)
      for (int j = 0; j < 30; ++j)
        for (int i = 0; i < 40; ++i) {
          const bool want = capsule_inside(Vec3(i, j, k), a, b, r);
          ASSERT_EQ(bool(m(i, j, k)), want) << i << "," << j << "," << k << " r " << r;
          n += want;
        }
    EXPECT_GT(n, 100u);
  }
}

TEST(Model, ConesMatchTheMaximisedDefinition) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 8; ++trial) {
    const Vec3 a(5 + 10 * u(rng), 5 + 20 * u(rng), 5 + 20 * u(rng)), b(20 + 15 * u(rng), 5 + 20 * u(rng), 5 + 20 * u(rng));
    const double ra = 1 + 7 * u(rng), rb = trial == 7 ? ra + 40 : 1 + 7 * u(rng);  // last: one sphere holds the other
    const Mask m = model_volume(two_nodes(a, ra, b, rb));
    std::size_t checked = 0;
    for (int k = 0; k < 30; ++k)
      for (int j = 0; j < 30; ++j)
        for (int i = 0; i < 40; ++i) {
          const double margin = cone_margin(Vec3(i, j, k), a, ra, b, rb);
          if (std::abs(margin) < 1e-9) continue;  // ties decided by rounding
          ASSERT_EQ(bool(m(i, j, k)), margin > 0) << trial << " at " << i << "," << j << "," << k;
          ++checked;
        }
    EXPECT_GT(checked, 30000u);
  }
}

TEST(Model, MillimetreModelsUseTheGeometry) {
  ModelSkeleton m = two_nodes(Vec3(4, 6, 6), 3, Vec3(20, 6, 6), 3, {30, 12, 12});
  m.in_mm = true;
  m.grid.spacing = {0.5, 1, 1};
  m.grid.origin = {2, 0, 0};
  const Mask v = model_volume(m);
  // x index = (x_mm - 2) / 0.5: the capsule's axis runs from index 4 to 36 (clipped at 29).
  for (int k = 0; k < 12; ++k)
    for (int i = 0; i < 30; ++i) {
      const double x = 2 + 0.5 * i;  // world mm of index i
      EXPECT_EQ(bool(v(i, 6, k)), capsule_inside(Vec3(x, 6, k), Vec3(4, 6, 6), Vec3(20, 6, 6), 3)) << i << "," << k;
    }
  EXPECT_TRUE(v(0, 6, 6));   // x = 2 mm, within 3 mm of the end at 4 mm
  EXPECT_FALSE(v(0, 6, 9));  // 2 mm off x, 3 mm off the axis: outside
}

TEST(Model, AModelledCharacterSkeletonisesAsOneObject) {
  ModelSkeleton m;
  m.grid.dims = {64, 48, 48};
  m.nodes = {{"hip", Vec3(32, 24, 20), 6}, {"neck", Vec3(32, 24, 34), 5}, {"head", Vec3(32, 24, 41), 5},
             {"l_hand", Vec3(14, 24, 30), 2.5}, {"r_hand", Vec3(50, 24, 30), 2.5},
             {"l_foot", Vec3(24, 24, 3), 3}, {"r_foot", Vec3(40, 24, 3), 3}};
  m.edges = {{0, 1}, {1, 2}, {1, 3}, {1, 4}, {0, 5}, {0, 6}};
  const Mask v = model_volume(m);
  EXPECT_EQ(count_components(v), 1u);
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(v));
  EXPECT_EQ(t.components(), 1u);
  EXPECT_GT(t.nodes.size(), 50u);
}

TEST(Model, CyclesSelfEdgesBadRadiiAndEmptyModelsAreRefused) {
  ModelSkeleton m = two_nodes(Vec3(5, 5, 5), 3, Vec3(20, 5, 5), 3);
  m.nodes.push_back({"c", Vec3(10, 15, 5), 3});
  m.edges = {{0, 1}, {1, 2}, {2, 0}};
  EXPECT_THROW(model_volume(m), InvalidData);
  m.edges = {{0, 0}};
  EXPECT_THROW(model_volume(m), InvalidData);
  m.edges = {{0, 1}};
  m.nodes[2].radius = -1;
  EXPECT_THROW(model_volume(m), InvalidData);
  m.nodes[2].radius = std::nan("");
  EXPECT_THROW(model_volume(m), InvalidData);
  ModelSkeleton far = two_nodes(Vec3(500, 500, 500), 3, Vec3(600, 500, 500), 3);
  EXPECT_THROW(model_volume(far), InvalidData);
  EXPECT_THROW(parse_model(R"({"grid":{"dims":[8,8,8]},"nodes":[{"position":[1,1,1],"radius":1}],"edges":[[0,5]]})", "m.json"),
               InvalidData);
  EXPECT_THROW(parse_model(R"({"grid":{"dims":[8,8,8]},"nodes":[{"id":"a","position":[1,1,1],"radius":1},{"id":"a","position":[2,2,2],"radius":1}]})", "m.json"),
               InvalidData);
  EXPECT_THROW(parse_model(R"({"grid":{"dims":[8,0,8]},"nodes":[{"position":[1,1,1],"radius":1}]})", "m.json"), InvalidData);
  EXPECT_NO_THROW(parse_model(R"({"format":"voxrig-model","version":1,"grid":{"dims":[8,8,8]},"nodes":[{"position":[4,4,4],"radius":2}]})", "m.json"));
}
