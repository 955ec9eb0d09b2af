#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <numeric>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;

namespace {
double total(const std::vector<WeightedEdge>& e) {
  double t = 0;
  for (const auto& x : e) t += x.w;
  return t;
}

// Random points on a lattice (many equal weights) or in a continuum.
MstPoints random_points(int n, unsigned seed, bool lattice, int extent = 20) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> c(0, extent - 1), d(3, 30);
  std::uniform_real_distribution<double> u(0, extent);
  MstPoints p;
  for (int i = 0; i < n; ++i) {
    p.position.push_back(lattice ? Vec3(c(rng), c(rng), c(rng)) : Vec3(u(rng), u(rng), u(rng)));
    p.dt.push_back(d(rng));
  }
  return p;
}

bool spans_without_cycle(int n, const std::vector<WeightedEdge>& e) {
  if (int(e.size()) != n - 1) return false;
  std::vector<int> p(static_cast<std::size_t>(n));
  std::iota(p.begin(), p.end(), 0);
  auto find = [&](int x) {
    while (p[std::size_t(x)] != x) x = p[std::size_t(x)] = p[std::size_t(p[std::size_t(x)])];
    return x;
  };
  for (const auto& x : e) {
    const int a = find(x.u), b = find(x.v);
    if (a == b) return false;
    p[std::size_t(a)] = b;
  }
  return true;
}
}  // namespace

TEST(Mst, WeightEqualsPrimOnRandomPoints) {
  for (unsigned seed = 1; seed <= 8; ++seed)
    for (double alpha : {0.0, 0.5, 0.9, 1.0}) {
      const bool lattice = seed % 2 == 0;
      const auto pts = random_points(150 + 40 * int(seed), seed, lattice);
      const auto fast = minimum_spanning_forest(pts, alpha);
      const auto ref = prim_complete_graph(pts, alpha);
      SCOPED_TRACE(testing::Message() << "seed " << seed << " alpha " << alpha);
      EXPECT_TRUE(spans_without_cycle(int(pts.position.size()), fast));
      EXPECT_NEAR(total(fast), total(ref), 1e-9 * std::max(1.0, total(ref)));
      // The order (W, min id, max id) is strict, so the tree itself is unique.
      ASSERT_EQ(fast.size(), ref.size());
      for (std::size_t i = 0; i < fast.size(); ++i) {
        EXPECT_EQ(fast[i].u, ref[i].u);
        EXPECT_EQ(fast[i].v, ref[i].v);
      }
    }
}

TEST(Mst, ClusteredPointsFarApart) {
  // Two dense clusters 200 voxels apart: the heaviest edge is long, as between skeleton pieces.
  MstPoints p = random_points(300, 3, true, 8);
  const MstPoints q = random_points(300, 4, true, 8);
  for (std::size_t i = 0; i < q.position.size(); ++i) {
    p.position.push_back(q.position[i] + Vec3(200, 0, 0));
    p.dt.push_back(q.dt[i]);
  }
  const auto fast = minimum_spanning_forest(p, 0.9);
  EXPECT_TRUE(spans_without_cycle(600, fast));
  EXPECT_NEAR(total(fast), total(prim_complete_graph(p, 0.9)), 1e-9 * total(fast));
}

TEST(Mst, IdenticalForAnyThreadCount) {
  const auto pts = random_points(3000, 11, true, 30);
  std::vector<WeightedEdge> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = minimum_spanning_forest(pts, 0.9);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = minimum_spanning_forest(pts, 0.9);
  }
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].u, two[i].u);
    EXPECT_EQ(one[i].v, two[i].v);
  }
}

TEST(Mst, CullingLeavesAForestOfTheShortEdges) {
  MstPoints p;
  for (int i = 0; i < 5; ++i) p.position.push_back(Vec3(i, 0, 0)), p.dt.push_back(3);
  for (int i = 0; i < 5; ++i) p.position.push_back(Vec3(50 + i, 0, 0)), p.dt.push_back(3);
  EXPECT_EQ(minimum_spanning_forest(p, 0.9).size(), 9u);
  const auto culled = minimum_spanning_forest(p, 0.9, 5.0);
  EXPECT_EQ(culled.size(), 8u);
  for (const auto& e : culled) EXPECT_LE((p.position[std::size_t(e.u)] - p.position[std::size_t(e.v)]).norm(), 5.0);
}

TEST(SkeletonTree, RootIdsAndParents) {
  Skeleton s;
  s.grid = fixtures::dims(10, 10, 10);
  // Raster order; two voxels share the largest DT: the first in (k,j,i) order is the root.
  s.voxels = {{{1, 1, 1}, 3, 0, false}, {{2, 1, 1}, 9, 0, false}, {{3, 1, 1}, 6, 0, false},
              {{2, 2, 1}, 9, 0, false}, {{5, 5, 5}, 4, 0, false}};
  const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9});
  EXPECT_EQ(t.root, 0);
  EXPECT_EQ(t.nodes[0].voxel, (Index3{2, 1, 1}));
  EXPECT_EQ(t.nodes[0].parent, -1);
  EXPECT_EQ(t.components(), 1u);
  for (std::size_t i = 1; i < t.nodes.size(); ++i) {
    EXPECT_GE(t.nodes[i].parent, 0);
    EXPECT_LT(t.nodes[i].parent, int(i));  // breadth-first ids
  }
  for (const auto& n : t.nodes) EXPECT_EQ(n.position, Vec3(n.voxel[0], n.voxel[1], n.voxel[2]));
}

TEST(SkeletonTree, InsectTreeSpansAndIsDeterministic) {
  const Insect in = generate_insect();
  const Skeleton s = extract_skeleton(in.mask, {.thinness = 2.0});
  const SkeletonTree a = build_skeleton_tree(s, {.alpha = 0.9});
  const SkeletonTree b = build_skeleton_tree(s, {.alpha = 0.9});
  ASSERT_EQ(a.nodes.size(), s.voxels.size());
  EXPECT_EQ(a.components(), 1u);
  int roots = 0;
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    roots += a.nodes[i].parent < 0;
    EXPECT_EQ(a.nodes[i].parent, b.nodes[i].parent);
    EXPECT_EQ(a.nodes[i].voxel, b.nodes[i].voxel);
  }
  EXPECT_EQ(roots, 1);
  const auto ref = prim_complete_graph(mst_points(s), 0.9);
  EXPECT_NEAR(a.total_weight, total(ref), 1e-9 * a.total_weight);
  // Root: the largest DT.
  for (const auto& n : a.nodes) EXPECT_LE(n.dt, a.nodes[0].dt);
}

TEST(SkeletonTree, CulledForestSaysSo) {
  const Insect in = generate_insect();
  const Skeleton s = extract_skeleton(in.mask, {.thinness = 2.6});
  const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9, .cull_distance = 1.5});
  EXPECT_GT(t.components(), 1u);
  int roots = 0;
  for (const auto& n : t.nodes) roots += n.parent < 0;
  EXPECT_EQ(std::size_t(roots), t.components());
}

TEST(SkeletonTree, BadOptions) {
  Skeleton s;
  s.grid = fixtures::dims(4, 4, 4);
  s.voxels = {{{1, 1, 1}, 3, 0, false}};
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = 1.5}), InvalidArgument);
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = -0.01}), InvalidArgument);
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = 0.9, .cull_distance = -1.0}), InvalidArgument);
  Skeleton empty;
  empty.grid = s.grid;
  EXPECT_THROW(build_skeleton_tree(empty), InvalidData);
  EXPECT_EQ(build_skeleton_tree(s).nodes.size(), 1u);
}

TEST(SkeletonTree, AnisotropicSpacingUsesMillimetres) {
  Skeleton s;
  s.grid = fixtures::dims(10, 10, 10);
  s.grid.spacing = {1.0, 1.0, 4.0};
  // Node 0 has two candidates: one voxel away in z (4 mm) or two voxels in x (2 mm).
  s.voxels = {{{2, 2, 2}, 9, 0, false}, {{4, 2, 2}, 9, 0, false}, {{2, 2, 3}, 9, 0, false}};
  const MstPoints p = mst_points(s);
  EXPECT_DOUBLE_EQ((p.position[0] - p.position[2]).norm(), 4.0);
  const auto e = minimum_spanning_forest(p, 1.0);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].u, 0);
  EXPECT_EQ(e[0].v, 1);  // the 2 mm edge
}
