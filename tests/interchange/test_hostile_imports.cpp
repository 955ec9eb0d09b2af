// Hostile glTF and BVH files: each case was a crash, a hang or an out-of-bounds read before the
// reader checked it, and must now be one InvalidData with a message naming the fault.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const SkeletonTree& tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(generate_insect().mask, {.thinness = 2.0}));
  return t;
}

fs::path temp(const std::string& name) {
  static const fixtures::TempDir dir("hostile");  // one per test process, removed at its end
  return dir / name;
}

// A valid glTF (JSON with an embedded buffer) of the rest pose and a two-key clip.
json valid_gltf() {
  const SkeletonTree& t = tree();
  Animation a;
  a.fps = 4;
  Keyframe k0, k1;
  k1.time = 1.0;
  k1.pose.root_translation = Vec3(1, 0, 0);
  a.keys = {k0, k1};
  const Rig rig = make_rig(t, a);
  const fs::path p = temp("valid.gltf");
  write_gltf(p, rig, bake(a, rig));
  std::ifstream in(p);
  json j = json::parse(in);
  fs::remove(p);
  return j;
}

// Writes `text` as NAME, imports it with `read` against the tree; returns the error message
// (empty when it was read).
template <class Read>
std::string import_error(const std::string& name, const std::string& text, Read&& read) {
  const fs::path p = temp(name);
  std::ofstream(p) << text;
  std::string msg;
  try {
    read(p, tree());
  } catch (const InvalidData& e) {
    msg = e.what();
  }
  fs::remove(p);
  return msg;
}

std::string read_error(const json& j) {
  return import_error("case.gltf", j.dump(), [](const fs::path& p, const SkeletonTree& t) { read_gltf(p, t); });
}

// The accessor the reader always reads: the skin's inverse bind matrices.
std::size_t ibm_accessor(const json& j) { return j["skins"][0]["inverseBindMatrices"].get<std::size_t>(); }

std::string bvh_error(const std::string& text) {
  return import_error("case.bvh", text, [](const fs::path& p, const SkeletonTree& t) { read_bvh(p, t); });
}

}  // namespace

TEST(HostileGltf, TheValidFileIsRead) { EXPECT_EQ(read_error(valid_gltf()), ""); }

TEST(HostileGltf, AccessorNamingAMissingBufferViewIsRefused) {
  json j = valid_gltf();
  j["accessors"][ibm_accessor(j)]["bufferView"] = 4000;
  const std::string e = read_error(j);
  EXPECT_NE(e.find("does not exist"), std::string::npos) << e;
}

TEST(HostileGltf, BufferViewNamingAMissingBufferIsRefused) {
  json j = valid_gltf();
  for (auto& v : j["bufferViews"]) v["buffer"] = 7;
  EXPECT_NE(read_error(j), "");
}

TEST(HostileGltf, AccessorCountThatOverflowsCountTimesStrideIsRefused) {
  // 2^62 + 1 elements of 4 bytes wrap to 4 bytes in 64 bits: the old size check passed.
  json j = valid_gltf();
  j["accessors"][ibm_accessor(j)]["count"] = (std::uint64_t(1) << 58) + 1;  // * 64 bytes wraps
  const std::string e = read_error(j);
  EXPECT_NE(e.find("runs past"), std::string::npos) << e;
}

TEST(HostileGltf, BufferViewOffsetPastItsBufferIsRefused) {
  json j = valid_gltf();
  const std::size_t view = j["accessors"][ibm_accessor(j)]["bufferView"];
  j["bufferViews"][view]["byteOffset"] = std::uint64_t(1) << 62;
  EXPECT_NE(read_error(j), "");
}

TEST(HostileGltf, NodeCycleIsRefusedInsteadOfLoopingForever) {
  json j = valid_gltf();
  // The first joint's first child gets the first joint as its child: 0 -> c -> 0.
  const int root = j["skins"][0]["joints"][0];
  const int child = j["nodes"][std::size_t(root)]["children"][0];
  j["nodes"][std::size_t(child)]["children"].push_back(root);
  const std::string e = read_error(j);
  EXPECT_TRUE(e.find("cycle") != std::string::npos || e.find("more than one parent") != std::string::npos) << e;
}

TEST(HostileGltf, NodeCycleAwayFromTheSkinIsRefused) {
  json j = valid_gltf();
  const std::size_t n = j["nodes"].size();
  j["nodes"].push_back({{"name", "a"}, {"children", {n + 1}}});
  j["nodes"].push_back({{"name", "b"}, {"children", {n}}});
  const std::string e = read_error(j);
  EXPECT_NE(e.find("cycle"), std::string::npos) << e;
}

TEST(HostileGltf, SelfParentedNodeIsRefused) {
  json j = valid_gltf();
  j["nodes"][0]["children"].push_back(0);
  EXPECT_NE(read_error(j), "");
}

TEST(HostileGltf, UnknownInterpolationIsRefused) {
  json j = valid_gltf();
  j["animations"][0]["samplers"][0]["interpolation"] = "BEZIER";
  EXPECT_NE(read_error(j), "");
}

TEST(HostileGltf, RepeatedSkinJointIsRefused) {
  json j = valid_gltf();
  j["skins"][0]["joints"][1] = j["skins"][0]["joints"][0];
  EXPECT_NE(read_error(j), "");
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
