#include <gtest/gtest.h>

#include <numbers>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig;

namespace {
SkeletonTree spaced_chain(int n) { return fixtures::chain(n, {1, 1, 2}); }
}  // namespace

TEST(Limb, NodesBeyondTheJoint) {
  const SkeletonTree t = spaced_chain(6);
  EXPECT_EQ(limb_nodes(t, 2, 3), (std::vector<int>{3, 4, 5}));
  EXPECT_EQ(limb_nodes(t, 2, 1), (std::vector<int>{1, 0}));
  EXPECT_THROW(limb_nodes(t, 2, 4), InvalidArgument);
  EXPECT_THROW(limb_nodes(t, 2, 60), InvalidArgument);
}

TEST(Limb, RotationIsRigidInWorldSpace) {
  SkeletonTree t = spaced_chain(6);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(std::numbers::pi / 2, Vec3::UnitY()).toRotationMatrix();
  rotate_limb(t, 2, 3, R);
  const Geometry& g = t.grid;
  // Joint and the other side stay.
  EXPECT_EQ(t.nodes[2].position, Vec3(6, 8, 8));
  EXPECT_EQ(t.nodes[0].position, Vec3(4, 8, 8));
  // World distances to the joint are kept; x turned into -z (2 mm voxels in z).
  for (int i = 3; i < 6; ++i) {
    const double d = (g.index_to_world(t.nodes[std::size_t(i)].position) - g.index_to_world(t.nodes[2].position)).norm();
    EXPECT_NEAR(d, i - 2, 1e-12);
  }
  EXPECT_NEAR(t.nodes[5].position.z(), 8 - 3 / 2.0, 1e-12);
  EXPECT_NEAR(t.nodes[5].position.x(), 6, 1e-12);
}

TEST(Limb, InsectFrontLeftLegFolds) {
  const Insect in = generate_insect();
  const SkeletonTree rest = build_skeleton_tree(extract_skeleton(in.mask, {.thinness = 2.0}));
  const InsectLeg& leg = in.legs.front();
  const LimbChoice c = find_limb(rest, leg.hip, leg.foot);
  const auto limb = limb_nodes(rest, c.joint, c.child);
  // The limb holds the foot and not the root, and is a small part of the tree.
  EXPECT_TRUE(std::find(limb.begin(), limb.end(), nearest_node(rest, leg.foot)) != limb.end());
  EXPECT_TRUE(std::find(limb.begin(), limb.end(), rest.root) == limb.end());
  EXPECT_LT(limb.size(), rest.nodes.size() / 4);
  EXPECT_LT((rest.nodes[std::size_t(c.joint)].position - leg.hip).norm(), 8.0);
  SkeletonTree posed = rest;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-std::numbers::pi / 3, Vec3::UnitX()).toRotationMatrix();
  rotate_limb(posed, c.joint, c.child, R);
  const Mask a = reconstruct(rest), b = reconstruct(posed);
  const Quality q = compare(a, b);
  EXPECT_GT(q.missing, 100u);  // the leg moved away ...
  EXPECT_GT(q.extra, 100u);    // ... and grew elsewhere
  EXPECT_GT(q.dice, 0.8);      // the body stayed
  // ... to where the rotation puts it: the foot node at J + R (foot - J), and the regrown volume
  // solid there and empty where the foot was.
  const int foot = nearest_node(rest, leg.foot);
  const Vec3 J = rest.nodes[std::size_t(c.joint)].position, old_foot = rest.nodes[std::size_t(foot)].position;
  const Vec3 want = J + R * (old_foot - J);
  EXPECT_LT((posed.nodes[std::size_t(foot)].position - want).norm(), 1e-9);
  EXPECT_GT((want - old_foot).norm(), 10.0);  // a real move, not a twitch
  auto at = [](const Mask& m, const Vec3& p) { return m(int(std::lround(p.x())), int(std::lround(p.y())), int(std::lround(p.z()))) != 0; };
  EXPECT_TRUE(at(a, old_foot));
  EXPECT_FALSE(at(b, old_foot));
  EXPECT_TRUE(at(b, want));
  EXPECT_FALSE(at(a, want));
  // Every node of the limb moved rigidly; no node outside it moved.
  for (std::size_t i = 0; i < rest.nodes.size(); ++i) {
    const bool in_limb = std::find(limb.begin(), limb.end(), int(i)) != limb.end();
    const Vec3 p = rest.nodes[i].position, expect = in_limb ? Vec3(J + R * (p - J)) : p;
    ASSERT_LT((posed.nodes[i].position - expect).norm(), 1e-9) << "node " << i;
  }
}
