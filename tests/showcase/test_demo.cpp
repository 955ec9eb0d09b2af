// The demo: every file it promises, and figures in its summary that equal the library's own
// results for the insect (the skeleton, the tree, the regrowth that never adds a voxel).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/showcase/demo.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

TEST(Demo, WritesEveryFileAndItsFiguresAreTheLibrarys) {
  const fixtures::TempDir d("demo");
  const nlohmann::json j = run_demo({.output_dir = d / "out"});
  for (const char* f : {"insect.nrrd", "insect_tree.json", "insect_posed.nrrd", "insect_posed.vdb", "insect.png",
                        "fig_thinness.png", "fig_alpha.png", "report.html", "rig.bvh", "rig.glb", "summary.txt",
                        "trachea_tree.json", "trachea_path.json", "trachea_centerlines.vtp", "trachea_camera.glb",
                        "figure.nrrd", "figure_rig.json", "walk.bvh", "figure_walk.png"})
    EXPECT_TRUE(fs::is_regular_file(d / "out" / f)) << f;
  const Insect in = generate_insect();
  const Skeleton s = extract_skeleton(in.mask, {.thinness = 2.0});
  EXPECT_EQ(j["object_voxels"].get<std::size_t>(), count_nonzero(in.mask));
  EXPECT_EQ(j["skeletal_voxels"].get<std::size_t>(), s.voxels.size());
  EXPECT_EQ(j["tree"]["nodes"].get<std::size_t>(), s.voxels.size());
  EXPECT_EQ(j["rest_quality"]["extra"], 0);  // regrowth from a subset of the balls never adds
  EXPECT_EQ(j["thinness"], 2.0);
  EXPECT_EQ(read_tree(d / "out" / "insect_tree.json").nodes.size(), s.voxels.size());
  std::size_t frames = 0;
  for (const auto& e : fs::directory_iterator(d / "out" / j["animation"]["folder"].get<std::string>()))
    frames += e.path().filename().string().rfind("frame_", 0) == 0;
  EXPECT_EQ(frames, j["animation"]["frames"].get<std::size_t>());
  // The figure walks through its humanoid rig, the clip retargeted by its Mixamo names.
  EXPECT_EQ(j["walk"]["template"], "humanoid");
  EXPECT_EQ(j["walk"]["map"], "mixamo");
  EXPECT_EQ(j["walk"]["mapped_joints"], 22);
  std::size_t walk = 0;
  for (const auto& e : fs::directory_iterator(d / "out" / "walk")) walk += e.path().filename().string().rfind("frame_", 0) == 0;
  EXPECT_EQ(walk, j["walk"]["frames"].get<std::size_t>());
  EXPECT_EQ(walk, 24u);
}

TEST(Demo, AFileInTheWayOfTheFolderIsRefused) {
  const fixtures::TempDir d("demo_bad");
  std::ofstream(d / "taken") << "x";
  EXPECT_THROW(run_demo({.output_dir = d / "taken"}), IoError);
}
