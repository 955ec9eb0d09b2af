// The centreline tree: analytic tubes with known topology (a thick straight tube has no branch, a
// Y has one fork and three ends, two tubes are two pieces), the resampling's spacing, and
// invariants (nodes are tree nodes, parents first, options checked).
#include <gtest/gtest.h>

#include <map>

#include "path_fixtures.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/path/centerline_tree.hpp"

using namespace voxrig;
using namespace voxrig::fixtures;

namespace {

struct Shape {
  std::size_t ends = 0, forks = 0, roots = 0;
};
Shape shape_of(const SkeletonTree& t) {
  std::vector<int> deg(t.nodes.size(), 0);
  for (std::size_t i = 0; i < t.nodes.size(); ++i)
    if (t.nodes[i].parent >= 0) ++deg[i], ++deg[std::size_t(t.nodes[i].parent)];
  Shape s;
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    s.ends += deg[i] == 1, s.forks += deg[i] >= 3;
    s.roots += t.nodes[i].parent < 0;
  }
  return s;
}

Geometry grid(int nx, int ny, int nz) {
  Geometry g;
  g.dims = {nx, ny, nz};
  return g;
}

}  // namespace

TEST(CenterlineTree, AThickStraightTubeIsOneChainFromEndToEnd) {
  // A flat tube (16 x 6 voxels across): its skeleton at TP 2 is a ribbon, whose spanning tree
  // runs many strands and twigs along it.
  Mask m(grid(90, 30, 16), 0);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 30; ++j)
      for (int i = 10; i <= 80; ++i) m(i, j, k) = (j - 15) * (j - 15) / 64.0 + (k - 8) * (k - 8) / 9.0 <= 1;
  const SkeletonTree tree = tree_of(m);
  const Shape dense = shape_of(tree);
  ASSERT_GT(dense.ends, 4u) << "the dense tree should have twigs to prune";
  CenterlineTreeStats st;
  const SkeletonTree c = centerline_tree(tree, {}, {}, &st);
  const Shape s = shape_of(c);
  EXPECT_EQ(s.roots, 1u);
  EXPECT_EQ(s.forks, 0u);
  EXPECT_EQ(s.ends, 2u);
  EXPECT_GT(st.pruned_branches, 0u);
  // The chain spans the tube: its two ends near the caps (within the cap's radius).
  double lo = 1e9, hi = -1e9;
  for (const TreeNode& n : c.nodes) lo = std::min(lo, n.position.x()), hi = std::max(hi, n.position.x());
  EXPECT_LT(lo, 10 + 8);
  EXPECT_GT(hi, 80 - 8);
  for (const TreeNode& n : c.nodes) EXPECT_TRUE(m(n.voxel[0], n.voxel[1], n.voxel[2]));
  // Root: the node of largest radius.
  double rmax = 0;
  for (const TreeNode& n : c.nodes) rmax = std::max(rmax, n.dt);
  EXPECT_EQ(c.nodes[std::size_t(c.root)].dt, rmax);
}

TEST(CenterlineTree, AYHasOneForkAndThreeEnds) {
  const Mask m = tube(grid(70, 70, 24), {Vec3(35, 5, 12), Vec3(35, 32, 12)}, 6);
  Mask y = m;
  const Mask a = tube(grid(70, 70, 24), {Vec3(35, 32, 12), Vec3(10, 62, 12)}, 4);
  const Mask b = tube(grid(70, 70, 24), {Vec3(35, 32, 12), Vec3(60, 62, 12)}, 4);
  for (std::size_t i = 0; i < y.values().size(); ++i) y.values()[i] |= a.values()[i] | b.values()[i];
  const SkeletonTree c = centerline_tree(tree_of(y));
  const Shape s = shape_of(c);
  EXPECT_EQ(s.roots, 1u);
  EXPECT_EQ(s.forks, 1u);
  EXPECT_EQ(s.ends, 3u);
}

TEST(CenterlineTree, PiecesAreCutIntoTreesOfTheirOwn) {
  const Geometry g = grid(60, 40, 20);
  Mask m = tube(g, {Vec3(5, 10, 10), Vec3(55, 10, 10)}, 4);
  const Mask other = tube(g, {Vec3(5, 30, 10), Vec3(55, 30, 10)}, 3);
  for (std::size_t i = 0; i < m.values().size(); ++i) m.values()[i] |= other.values()[i];
  const SkeletonTree tree = tree_of(m);
  ASSERT_EQ(tree.roots.size(), 1u) << "the MST joins the two tubes";
  std::vector<int> piece(tree.nodes.size());
  for (std::size_t i = 0; i < piece.size(); ++i) piece[i] = tree.nodes[i].voxel[1] > 20;
  const SkeletonTree c = centerline_tree(tree, piece);
  EXPECT_EQ(c.roots.size(), 2u);
  for (const TreeNode& n : c.nodes) {
    if (n.parent >= 0) {
      EXPECT_EQ(n.voxel[1] > 20, c.nodes[std::size_t(n.parent)].voxel[1] > 20) << "an edge across pieces";
    }
  }
  EXPECT_THROW(centerline_tree(tree, std::vector<int>(3, 0)), InvalidArgument);
}

TEST(CenterlineTree, ResamplingKeepsTreeNodesAtAStepOfRadii) {
  const Mask m = tube(grid(120, 24, 24), {Vec3(6, 12, 12), Vec3(114, 12, 12)}, 5);
  const SkeletonTree tree = tree_of(m);
  std::map<Index3, double> dense;
  for (const TreeNode& n : tree.nodes) dense[n.voxel] = n.dt;
  for (double step : {1.0, 2.0}) {
    const SkeletonTree c = centerline_tree(tree, {}, {.significance = 1.0, .step = step});
    const double mm = c.metric.unit_mm(c.grid);
    for (std::size_t i = 0; i < c.nodes.size(); ++i) {
      const TreeNode& n = c.nodes[i];
      ASSERT_TRUE(dense.count(n.voxel)) << "every node is a node of the tree";
      EXPECT_EQ(dense[n.voxel], n.dt);
      if (n.parent < 0) continue;
      EXPECT_LT(n.parent, int(i));
      const TreeNode& p = c.nodes[std::size_t(n.parent)];
      // Arc length is at least the chord; a kept node is the first past the step, so the chord
      // is at most the step plus one voxel's diagonal beyond.
      EXPECT_LE((n.position - p.position).norm(), step * std::max(p.dt * mm, 3.0) + std::sqrt(3.0) + 1e-9);
    }
    // A straight tube of 108 voxels: about 108 / (step x r) nodes, not one per voxel.
    EXPECT_LT(c.nodes.size(), std::size_t(108 / (step * 4.0)) + 4);
  }
  EXPECT_THROW(centerline_tree(tree, {}, {.significance = -1}), InvalidArgument);
  EXPECT_THROW(centerline_tree(tree, {}, {.step = 0}), InvalidArgument);
  EXPECT_THROW(centerline_tree(SkeletonTree{}), InvalidData);
}
