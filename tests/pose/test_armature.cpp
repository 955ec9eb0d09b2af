// Armatures from trees: limbs at the ends and forks, bends by the tolerance, spurs pruned in the
// tree's radius unit, the same limbs on the Euclidean metric.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "pose_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/pose/limb.hpp"

using namespace voxrig;
using nlohmann::json;
using Eigen::Quaterniond;
using fixtures::angle_deg;
using fixtures::chain;
using fixtures::insect;
using fixtures::insect_tree;

TEST(Armature, InsectHasLegsAndAntennaeAsLimbs) {
  const SkeletonTree& t = insect_tree();
  const Armature a = build_armature(t);
  ASSERT_FALSE(a.joints.empty());
  EXPECT_EQ(a.joints[0].name, "root");
  std::set<std::string> names;
  int ends = 0;
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    names.insert(a.joints[j].name);
    if (j > 0) {
      EXPECT_LT(a.joints[j].parent, int(j));  // parents first
    }
    ends += a.joints[j].kind == JointKind::end;
  }
  EXPECT_EQ(names.size(), a.joints.size());  // unique names
  // Every foot is an end joint.
  for (const auto& leg : insect().legs) {
    double best = 1e9;
    for (const auto& j : a.joints)
      if (j.kind == JointKind::end) best = std::min(best, (t.nodes[std::size_t(j.node)].position - leg.foot).norm());
    EXPECT_LT(best, 4.0) << leg.name;
  }
  EXPECT_GE(ends, 8);   // 6 feet, 2 antennae (+ the abdomen's tip)
  EXPECT_LE(ends, 12);  // spurs of the body's medial surface are pruned
  // Every node is bound to a bone.
  for (int b : a.node_bone) {
    EXPECT_GE(b, 0);
    EXPECT_LT(b, int(a.joints.size()));
  }
  // Stable: the same tree gives the same armature.
  const Armature b = build_armature(t);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t j = 0; j < a.joints.size(); ++j) EXPECT_EQ(a.joints[j].name, b.joints[j].name);
}

TEST(Armature, BendsFollowTheTolerance) {
  SkeletonTree t = chain(30);
  for (int i = 15; i < 30; ++i) t.nodes[std::size_t(i)].position = Vec3(4 + 15, 8 + (i - 15), 8);  // an L
  for (auto& n : t.nodes) n.voxel = {int(n.position.x()), int(n.position.y()), int(n.position.z())};
  const Armature a = build_armature(t, {.tolerance = 1.0});
  ASSERT_EQ(a.joints.size(), 3u);  // root, the corner, the end
  EXPECT_EQ(a.joints[1].name, "bend_15");
  EXPECT_EQ(a.joints[2].name, "end_29");
}

// A Euclidean tree (radii in mm) gives the insect's limbs too: spur pruning and joint blending
// measure radii in the tree's own unit.
TEST(Armature, EuclideanTreeFindsTheSameLimbs) {
  const Metric e = Metric::for_grid(MetricKind::euclidean, insect().mask.geometry());
  const SkeletonTree t = build_skeleton_tree(extract_skeleton(insect().mask, {.thinness = 0.7, .metric = MetricKind::euclidean}));
  ASSERT_EQ(t.metric, e);
  const Armature a = build_armature(t);
  int ends = 0;
  for (const auto& j : a.joints) ends += j.kind == JointKind::end;
  for (const auto& leg : insect().legs) {
    double best = 1e9;
    for (const auto& j : a.joints)
      if (j.kind == JointKind::end) best = std::min(best, (t.nodes[std::size_t(j.node)].position - leg.foot).norm());
    EXPECT_LT(best, 4.0) << leg.name;
  }
  EXPECT_GE(ends, 8);
  EXPECT_LE(ends, 14);
}

// Regression: spur pruning measured Euclidean radii (mm) as chamfer units (a third of a voxel),
// so a 5 mm spur on a limb of radius 6 mm survived the 1.5-radius rule as a joint.
TEST(Armature, SpurPruningUsesTheTreesRadiusUnit) {
  SkeletonTree t = fixtures::chain(21);
  t.metric = Metric::for_grid(MetricKind::euclidean, t.grid);  // radius 6 means 6 mm
  for (int s = 1; s <= 5; ++s) {
    TreeNode n;
    n.voxel = {14, 8 + s, 8};
    n.position = Vec3(14, 8 + s, 8);
    n.dt = 3;
    n.parent = s == 1 ? 10 : int(t.nodes.size()) - 1;
    t.nodes.push_back(n);
  }
  const Armature a = build_armature(t);
  int ends = 0;
  for (const auto& j : a.joints) ends += j.kind == JointKind::end;
  EXPECT_EQ(ends, 1);  // only the chain's far end: the spur is pruned
}
