// Animations: keyframes baked into clips (linear, step and smooth interpolation), bad keyframes
// refused, and the rest clip.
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

TEST(Animation, InterpolationModes) {
  const SkeletonTree t = chain(21);
  auto anim = [&](const char* interp) {
    return parse_animation(json::parse(std::string(R"({"format": "voxrig-animation", "fps": 10, "interpolation": ")") + interp +
                                       R"(", "keyframes": [{"time": 0, "pose": {}},
          {"time": 1, "pose": {"rotations": [{"joint": 10, "axis": [0,0,1], "angle": 90}]}}]})"),
                           "a.json", ".");
  };
  for (const char* mode : {"linear", "step", "smooth"}) {
    const Animation a = anim(mode);
    const Rig rig = make_rig(t, a);
    const Clip c = bake(a, rig);
    ASSERT_EQ(c.frames(), 11);
    const int j = rig.armature.joint_of_node(10);
    const int bone = rig.armature.child_joints()[std::size_t(j)].front();
    const double mid = angle_deg(Quaterniond::Identity(), c.local[5][std::size_t(bone)]);
    const double q1 = angle_deg(Quaterniond::Identity(), c.local[2][std::size_t(bone)]);
    const double end = angle_deg(Quaterniond::Identity(), c.local[10][std::size_t(bone)]);
    EXPECT_NEAR(end, 90, 1e-9) << mode;
    const std::string m = mode;
    const double want_mid = m == "step" ? 0 : 45;
    const double want_q1 = m == "linear" ? 18 : m == "step" ? 0 : 90 * (0.04 * 3 - 2 * 0.008);
    EXPECT_NEAR(mid, want_mid, 1e-9) << mode;
    EXPECT_NEAR(q1, want_q1, 1e-9) << mode;
  }
}

TEST(Animation, KeyframesOutOfOrderAreRejected) {
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "voxrig-animation", "keyframes": [{"time": 1, "pose": {}}, {"time": 0.5, "pose": {}}]})"),
                               "a.json", "."),
               InvalidData);
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "voxrig-animation", "keyframes": []})"), "a.json", "."), InvalidData);
  EXPECT_THROW(parse_animation(json::parse(R"({"format": "other", "keyframes": [{"time": 0, "pose": {}}]})"), "a.json", "."), InvalidData);
}

TEST(Animation, RestClipIsOneFrameOfIdentityRotations) {
  const SkeletonTree t = chain(11);
  Animation a;
  a.keys = {Keyframe{}};
  const Rig rig = make_rig(t, a);
  const Clip c = rest_clip(rig);
  ASSERT_EQ(c.frames(), 1);
  ASSERT_EQ(c.local[0].size(), rig.armature.joints.size());
  for (const Quaterniond& q : c.local[0]) EXPECT_EQ(angle_deg(q, Quaterniond::Identity()), 0.0);
  EXPECT_EQ(c.root[0], Vec3::Zero());
  // Its frame is the rest tree, node for node.
  const SkeletonTree f = frame_tree(rig, c, 0);
  ASSERT_EQ(f.nodes.size(), t.nodes.size());
  for (std::size_t i = 0; i < t.nodes.size(); ++i) EXPECT_LT((f.nodes[i].position - t.nodes[i].position).norm(), 1e-12);
}
