#pragma once
// Shared by the pose, armature, animation and interchange tests: the built-in insect, its tree, an
// animation of one leg, and comparisons of clips.
#include <gtest/gtest.h>

#include <numbers>

#include "voxrig/generate/shapes.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::fixtures {

inline const Insect& insect() {
  static const Insect in = generate_insect();
  return in;
}

/// The insect's tree at TP 2 (alpha 0.9).
inline const SkeletonTree& insect_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(insect().mask, {.thinness = 2.0}));
  return t;
}

inline double angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180 / std::numbers::pi;
}

/// Three keys on the first leg of tree t (the insect's): a bend, a twist and a root move.
inline Animation leg_animation(const SkeletonTree& t) {
  const auto& leg = insect().legs.front();
  const LimbChoice c = find_limb(t, leg.hip, leg.foot);
  Animation a;
  a.fps = 12;
  Keyframe k0, k1, k2;
  k1.time = 0.5, k2.time = 1.0;
  k1.pose.rotations.push_back({{c.joint, "t"}, NodeRef{c.child, "t"}, Eigen::Quaterniond(Eigen::AngleAxisd(-1.0, Vec3::UnitX()))});
  k2.pose.rotations.push_back({{c.joint, "t"}, NodeRef{c.child, "t"}, Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Vec3(0.3, 0.5, 0.8).normalized()))});
  k2.pose.rotations.push_back({{0, "t"}, std::nullopt, Eigen::Quaterniond(Eigen::AngleAxisd(0.2, Vec3::UnitZ()))});
  k2.pose.root_translation = Vec3(3, -2, 1);
  a.keys = {k0, k1, k2};
  return a;
}

inline void expect_same_clip(const Clip& a, const Clip& b, double tol_deg, double tol_mm) {
  ASSERT_EQ(a.frames(), b.frames());
  EXPECT_NEAR(a.fps, b.fps, 1e-6);
  for (int f = 0; f < a.frames(); ++f) {
    ASSERT_EQ(a.local[std::size_t(f)].size(), b.local[std::size_t(f)].size());
    for (std::size_t j = 0; j < a.local[std::size_t(f)].size(); ++j)
      ASSERT_LT(angle_deg(a.local[std::size_t(f)][j], b.local[std::size_t(f)][j]), tol_deg) << "frame " << f << " joint " << j;
    EXPECT_LT((a.root[std::size_t(f)] - b.root[std::size_t(f)]).norm(), tol_mm);
  }
}

}  // namespace voxrig::fixtures
