// Centreline networks: branches between ends and junctions, the thickest end as the root, and
// children that start where their parent ends.
#include <gtest/gtest.h>

#include "path_fixtures.hpp"
#include "voxrig/path/network.hpp"

using namespace voxrig;
using fixtures::tree_of;
using fixtures::tube;

TEST(Network, YShapeHasThreeBranchesOneJunction) {
  // A thick stem splitting into two thinner arms: the stem's end is the network's root.
  const Geometry g = fixtures::dims(64, 64, 16);
  Mask m = tube(g, {Vec3(32, 6, 8), Vec3(32, 30, 8)}, 5);
  for (const auto& arm : {std::vector<Vec3>{Vec3(32, 30, 8), Vec3(12, 56, 8)}, std::vector<Vec3>{Vec3(32, 30, 8), Vec3(52, 56, 8)}}) {
    const Mask a = tube(g, arm, 3.5);
    for (std::size_t i = 0; i < m.size(); ++i) m.values()[i] |= a.values()[i];
  }
  const SkeletonTree t = tree_of(m);
  const Network net = centerline_network(t);
  ASSERT_EQ(net.branches.size(), 3u);
  int ends = 0, junctions = 0;
  for (const auto& v : net.vertices) (v.kind == "end" ? ends : junctions)++;
  EXPECT_EQ(ends, 3);
  EXPECT_EQ(junctions, 1);
  ASSERT_EQ(net.roots.size(), 1u);
  const Vec3 root = t.nodes[std::size_t(net.vertices[std::size_t(net.roots[0])].node)].position;
  EXPECT_LT(root.y(), 16) << "the root is the stem's end (the thickest end)";
  EXPECT_EQ(net.branches[0].parent, -1);
  EXPECT_EQ(net.branches[1].parent, 0);
  EXPECT_EQ(net.branches[2].parent, 0);
  // Children start where the parent ends, abscissae run on, frames too.
  for (int k = 1; k <= 2; ++k) {
    const auto& b = net.branches[std::size_t(k)];
    EXPECT_NEAR(b.abscissa0, net.branches[0].line.length_mm, 1e-9);
    EXPECT_LE((b.line.samples.front().world - net.branches[0].line.samples.back().world).norm(), 1e-9);
    EXPECT_GT(b.line.samples.front().up.dot(net.branches[0].line.samples.back().up), 0.5);
    expect_inside(m, b.line);
  }
}
