// glTF 2.0: round trips exact to float precision, hostile files (each a crash, a hang or an
// out-of-bounds read before the reader checked it) one InvalidData each, and the camera flight.
#include <gtest/gtest.h>

#include <cstring>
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
#include "../path/path_fixtures.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig::fixtures::imports;
using fixtures::slurp;
using fixtures::y_tree;

TEST(Interchange, GltfRoundTripIsExactForRotations) {
  const SkeletonTree& t = insect_tree();
  const Animation a = leg_animation(t);
  const Rig rig = make_rig(t, a);
  const Clip clip = bake(a, rig);
  const fixtures::TempDir d("glb");
  const fs::path p = d / "clip.glb";
  write_gltf(p, rig, clip);
  const ImportedClip back = read_gltf(p, t);
  expect_same_clip(clip, back.clip, 2e-4, 1e-3);  // float32 storage
  // The re-imported animation regrows the same frames but for voxels that float32 storage can
  // flip: those within the norm's Lipschitz bound (sqrt(11) for <3,4,5>) times the largest centre
  // shift of some ball's boundary. Any other difference is a real error.
  const ChamferNorm N(ChamferWeights::borgefors345());
  for (int f = 0; f < clip.frames(); ++f) {
    const SkeletonTree ta = frame_tree(rig, clip, f), tb = frame_tree(back.rig, back.clip, f);
    ASSERT_EQ(ta.nodes.size(), tb.nodes.size());
    double shift = 0;
    for (std::size_t i = 0; i < ta.nodes.size(); ++i)
      shift = std::max(shift, (ta.nodes[i].position - tb.nodes[i].position).norm());
    EXPECT_LT(shift, 1e-3) << "frame " << f;
    const double eps = std::sqrt(11.0) * shift + 1e-9;
    const Mask a = reconstruct(ta), b = reconstruct(tb);
    for (int k = 0; k < a.nz(); ++k)
      for (int j = 0; j < a.ny(); ++j)
        for (int i = 0; i < a.nx(); ++i) {
          if (a(i, j, k) == b(i, j, k)) continue;
          bool on_boundary = false;
          for (const TreeNode& n : ta.nodes) {
            const Vec3 d = Vec3(i, j, k) - n.position;
            if (std::abs(N(d.x(), d.y(), d.z()) - n.dt) <= eps) on_boundary = true;
          }
          EXPECT_TRUE(on_boundary) << "frame " << f << " voxel " << i << "," << j << "," << k << " differs away from every boundary";
        }
  }
}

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

TEST(CenterlineFormats, CameraGlbHoldsOneKeyPerSample) {
  const SkeletonTree t = y_tree();
  const auto e = longest_path_ends(t);
  const Centerline line = path_between(t, e[0], e[1]);
  const fixtures::TempDir d("centerline");
  write_camera_gltf(d / "cam.glb", line, 70, 1.5, 25);
  const std::string glb = slurp(d / "cam.glb");
  ASSERT_GT(glb.size(), 20u);
  ASSERT_EQ(glb.substr(0, 4), "glTF");
  std::uint32_t json_len;
  std::memcpy(&json_len, glb.data() + 12, 4);
  const auto j = nlohmann::json::parse(glb.substr(20, json_len));
  ASSERT_EQ(j["cameras"].size(), 1u);
  EXPECT_EQ(j["cameras"][0]["type"], "perspective");
  EXPECT_NEAR(j["cameras"][0]["perspective"]["yfov"].get<double>(), 70 * M_PI / 180, 1e-6);
  const auto& an = j["animations"][0];
  ASSERT_EQ(an["channels"].size(), 2u);
  const int input = an["samplers"][0]["input"];
  EXPECT_EQ(j["accessors"][std::size_t(input)]["count"].get<std::size_t>(), line.samples.size());
  EXPECT_NEAR(j["accessors"][std::size_t(input)]["max"][0].get<double>(), (line.samples.size() - 1) / 25.0, 1e-5);
}
