// BVH: round trips exact for rotations, another armature refused, non-finite numbers refused,
// and hostile files (each a crash or a hang before the reader checked it) one InvalidData each.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>

#include "../pose/pose_fixtures.hpp"
#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
using nlohmann::json;
using Eigen::Quaterniond;
namespace fs = std::filesystem;
using fixtures::expect_same_clip;
using fixtures::insect;
using fixtures::insect_tree;
using fixtures::leg_animation;
#include "import_fixtures.hpp"

using namespace voxrig::fixtures::imports;

TEST(Interchange, BvhRoundTripIsExactForRotations) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const Clip clip = bake(a, rig);
  const fixtures::TempDir d("bvh");
  const fs::path p = d / "clip.bvh";
  write_bvh(p, rig, clip);
  const ImportedClip back = read_bvh(p, t);
  ASSERT_EQ(back.rig.armature.joints.size(), rig.armature.joints.size());
  expect_same_clip(clip, back.clip, 1e-7, 1e-7);
}

TEST(Interchange, AnotherArmatureIsRejected) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const fixtures::TempDir d("other-armature");
  const fs::path p = d / "other.bvh";
  write_bvh(p, rig, bake(a, rig));
  const SkeletonTree other = build_skeleton_tree(extract_skeleton(generate_ellipsoid(), {.thinness = 2.0}));
  try {
    read_bvh(p, other);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("different armature"), std::string::npos) << e.what();
  }
  // A malformed file names its line.
  std::ofstream(p) << "HIERARCHY\nROOT root\n{\n  OFFSET 1 2\n}\n";
  try {
    read_bvh(p, t);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
  const fs::path g = d / "bad.glb";
  std::ofstream(g) << "glTF garbage";
  EXPECT_THROW(read_gltf(g, t), InvalidData);
}

TEST(Interchange, NonFiniteNumbersInAnAnimationAreRejected) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const fixtures::TempDir d("nan");
  const fs::path p = d / "nan.bvh";
  write_bvh(p, rig, bake(a, rig));
  std::ifstream in(p);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.rfind(' ') + 1, std::string::npos, "nan\n");  // the last value of the last frame
  std::ofstream(p) << text;
  try {
    read_bvh(p, t);
    FAIL();
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
}

TEST(HostileBvh, DeeplyNestedJointsAreRefusedWithoutStackOverflow) {
  // 200,000 nested joints: the recursive parser ran out of stack long before the end.
  std::string s = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  const int depth = 200000;
  s.reserve(std::size_t(depth) * 60);
  for (int i = 0; i < depth; ++i) s += "JOINT j{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  // Never closed: the file ends inside the deepest joint.
  const std::string e = bvh_error(s);
  EXPECT_NE(e.find("line"), std::string::npos) << e;
}

TEST(HostileBvh, DeepButClosedHierarchyIsReadAndCheckedAgainstTheTree) {
  std::string s = "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  const int depth = 100000;
  for (int i = 0; i < depth; ++i) s += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 0; i < depth; ++i) s += "}\n";
  s += "}\nMOTION\nFrames: 1\nFrame Time: 0.1\n";
  const std::string e = bvh_error(s);
  EXPECT_NE(e, "");  // not this tree's armature; no crash on the way
}
