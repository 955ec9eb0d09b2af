#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// A file name of this test process's own: gtest_discover_tests runs every test as a process of its
// own, in parallel under ctest -j, so a shared name lets one test read another's file.
fs::path private_temp(const std::string& stem) {
  static const fixtures::TempDir dir("tree-io");  // one per test process, removed at its end
  return dir / (stem + ".json");
}

SkeletonTree small_tree() {
  const Mask m = generate_ellipsoid();
  Skeleton s = extract_skeleton(m, {.thinness = 2.0});
  s.grid.spacing = {0.5, 0.5, 1.25};
  s.grid.origin = {-10, 3, 7};
  return build_skeleton_tree(s, {.alpha = 0.8});
}
}  // namespace

TEST(TreeIo, JsonRoundTripKeepsEverything) {
  SkeletonTree t = small_tree();
  t.nodes[3].position += Vec3(0.25, -0.5, 1.0);
  t.nodes[4].dt = 7.5;
  const SkeletonTree u = tree_from_json(nlohmann::json::parse(tree_to_json(t).dump()));
  EXPECT_EQ(u.grid, t.grid);
  EXPECT_EQ(u.root, t.root);
  EXPECT_EQ(u.alpha, t.alpha);
  EXPECT_EQ(u.thinness, t.thinness);
  ASSERT_EQ(u.nodes.size(), t.nodes.size());
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    EXPECT_EQ(u.nodes[i].voxel, t.nodes[i].voxel);
    EXPECT_EQ(u.nodes[i].position, t.nodes[i].position);
    EXPECT_EQ(u.nodes[i].dt, t.nodes[i].dt);
    EXPECT_EQ(u.nodes[i].parent, t.nodes[i].parent);
  }
}

TEST(TreeIo, ContractFields) {
  const nlohmann::json j = tree_to_json(small_tree());
  EXPECT_EQ(j["format"], "voxrig-skeleton-tree");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["metric"], "chamfer345");
  EXPECT_EQ(j["grid"]["direction"].size(), 9u);
  EXPECT_EQ(j["root"], 0);
  const auto& n0 = j["nodes"][0];
  EXPECT_EQ(n0["id"], 0);
  EXPECT_EQ(n0["parent"], -1);
  EXPECT_TRUE(n0["dt"].is_number_integer());
  EXPECT_EQ(n0["voxel"].size(), 3u);
  EXPECT_EQ(n0["position"][0].get<double>(), n0["voxel"][0].get<double>());
}

TEST(TreeIo, MalformedFilesNameThePlace) {
  const nlohmann::json good = tree_to_json(small_tree());
  auto expect_bad = [&](nlohmann::json j, const std::string& where) {
    try {
      tree_from_json(j, "t.json");
      FAIL() << "accepted " << where;
    } catch (const InvalidData& e) {
      EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("t.json"), std::string::npos);
    }
  };
  auto j = good;
  j["format"] = "something";
  expect_bad(j, "format");
  j = good;
  j["nodes"][2]["parent"] = 99999;
  expect_bad(j, "nodes[2].parent");
  j = good;
  j["nodes"][1]["parent"] = 2;
  j["nodes"][2]["parent"] = 1;
  expect_bad(j, "cycle");
  j = good;
  j["nodes"][3]["dt"] = -1;
  expect_bad(j, "nodes[3].dt");
  j = good;
  j["nodes"][3]["position"] = {1, 2};
  expect_bad(j, "nodes[3].position");
  j = good;
  j["grid"]["spacing"][1] = 0;
  expect_bad(j, "grid");
  j = good;
  j["root"] = 5;
  expect_bad(j, "root");
  j = good;
  j.erase("nodes");
  expect_bad(j, "nodes");
}

TEST(TreeIo, FileErrors) {
  EXPECT_THROW(read_tree("/nonexistent/voxrig.json"), IoError);
  const fs::path p = private_temp("voxrig-bad-tree");
  std::ofstream(p) << "{\"format\": \"voxrig-skeleton-tree\", \"version\": 1, ";
  EXPECT_THROW(read_tree(p), InvalidData);
  fs::remove(p);
}

// A file written before metrics existed has no dt_unit and says chamfer345: it reads as the
// <3,4,5> chamfer metric, also on an anisotropic grid (those trees were built in index space).
TEST(TreeIo, TreesFromBeforeMetricsReadAsChamfer345) {
  const std::string old = R"({"format": "voxrig-skeleton-tree", "version": 1,
    "grid": {"dims": [8, 8, 8], "spacing": [1, 1, 2], "origin": [0, 0, 0], "direction": [1,0,0, 0,1,0, 0,0,1]},
    "metric": "chamfer345", "thinness": 2.0, "alpha": 0.9, "root": 0,
    "nodes": [{"id": 0, "voxel": [4,4,4], "position": [4,4,4], "dt": 9, "parent": -1},
              {"id": 1, "voxel": [5,4,4], "position": [5,4,4], "dt": 6, "parent": 0}]})";
  const SkeletonTree t = tree_from_json(nlohmann::json::parse(old));
  EXPECT_EQ(t.metric, Metric::chamfer345());
  EXPECT_EQ(t.metric.name(), "chamfer345");
  EXPECT_EQ(t.nodes[1].rotation.w(), 1.0);
  // Through the file reader's fast path too.
  const fs::path p = private_temp("voxrig_old_tree");
  std::ofstream(p) << old;
  const SkeletonTree u = read_tree(p);
  EXPECT_EQ(u.metric, Metric::chamfer345());
  EXPECT_EQ(u.nodes.size(), 2u);
  fs::remove(p);
}

TEST(TreeIo, MetricAndUnitRoundTripAndMismatchIsRefused) {
  SkeletonTree t = small_tree();
  t.metric = Metric::for_grid(MetricKind::euclidean, t.grid);
  t.thinness = 0.5;  // mm, inside this metric's range
  nlohmann::json j = tree_to_json(t);
  EXPECT_EQ(j["metric"], "euclidean");
  EXPECT_EQ(j["dt_unit"], "mm");
  EXPECT_EQ(tree_from_json(j).metric, t.metric);
  j["dt_unit"] = "chamfer";
  EXPECT_THROW(tree_from_json(j), InvalidData);
  t.metric = Metric::for_grid(MetricKind::chamfer, t.grid);  // 0.5 x 0.5 x 1.25: not 3,4,5
  j = tree_to_json(t);
  EXPECT_EQ(j["metric"], "chamfer");
  EXPECT_EQ(j["chamfer_weights"].size(), 7u);
  EXPECT_EQ(tree_from_json(j).metric.weights, t.metric.weights);
  j["metric"] = "manhattan";
  EXPECT_THROW(tree_from_json(j), InvalidData);
}

namespace {
// The message of reading `j` after `edit`, through the file reader (fast path and fallback).
std::string read_error(const std::function<void(nlohmann::json&)>& edit) {
  const SkeletonTree t = small_tree();
  nlohmann::json j = tree_to_json(t);
  edit(j);
  const fs::path p = private_temp("voxrig_bad_tree");
  std::ofstream(p) << j.dump(1);
  try {
    read_tree(p);
  } catch (const InvalidData& e) {
    fs::remove(p);
    return e.what();
  }
  fs::remove(p);
  return "";
}
}  // namespace

TEST(TreeIo, ParentOfTwoToThe64MinusOneIsNotARoot) {
  const std::string e = read_error([](nlohmann::json& j) { j["nodes"][3]["parent"] = 18446744073709551615ULL; });
  EXPECT_NE(e.find("nodes[3].parent"), std::string::npos) << e;
}

TEST(TreeIo, ThinnessOutsideTheMetricsRangeIsRefused) {
  EXPECT_NE(read_error([](nlohmann::json& j) { j["thinness"] = 5.0; }).find("thinness"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["thinness"] = -1.0; }).find("thinness"), std::string::npos);
}

TEST(TreeIo, WronglyTypedOptionalFieldsAreRefusedNotIgnored) {
  EXPECT_NE(read_error([](nlohmann::json& j) { j["lossless"] = "yes"; }).find("lossless"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["object_voxels"] = -4; }).find("object_voxels"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["object_voxels"] = 1.5; }).find("object_voxels"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["total_weight"] = "heavy"; }).find("total_weight"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["nodes"][2]["cmb"] = 1; }).find("nodes[2].cmb"), std::string::npos);
  EXPECT_NE(read_error([](nlohmann::json& j) { j["cull_distance"] = 0; }).find("cull_distance"), std::string::npos);
  EXPECT_EQ(read_error([](nlohmann::json& j) { j.erase("lossless"); }), "");  // absent is fine
}
