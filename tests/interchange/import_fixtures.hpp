#pragma once
// Shared by the BVH and glTF tests: hostile files written next to a valid one and imported
// against the insect's tree, their error messages returned.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/skeleton/thinness.hpp"

namespace voxrig::fixtures::imports {

namespace fs = std::filesystem;
using nlohmann::json;

inline const SkeletonTree& tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(generate_insect().mask, {.thinness = 2.0}));
  return t;
}

inline fs::path temp(const std::string& name) {
  static const fixtures::TempDir dir("hostile");  // one per test process, removed at its end
  return dir / name;
}

// A valid glTF (JSON with an embedded buffer) of the rest pose and a two-key clip.
inline json valid_gltf() {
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

inline std::string read_error(const json& j) {
  return import_error("case.gltf", j.dump(), [](const fs::path& p, const SkeletonTree& t) { read_gltf(p, t); });
}

// The accessor the reader always reads: the skin's inverse bind matrices.
inline std::size_t ibm_accessor(const json& j) { return j["skins"][0]["inverseBindMatrices"].get<std::size_t>(); }

inline std::string bvh_error(const std::string& text) {
  return import_error("case.bvh", text, [](const fs::path& p, const SkeletonTree& t) { read_bvh(p, t); });
}

}  // namespace voxrig::fixtures::imports
