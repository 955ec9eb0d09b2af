// The library's read -> segment -> DT -> skeleton -> tree path: equal to its stages called by
// hand, on both metrics, with its timings, its rules and its errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// A file of this test in a temporary folder, removed with the object.
struct TempFile {
  fixtures::TempDir dir{"skeletonize"};
  fs::path path;
  explicit TempFile(const std::string& name) : path(dir / name) {}
};

void expect_same(const Skeleton& a, const Skeleton& b) {
  ASSERT_EQ(a.voxels.size(), b.voxels.size());
  for (std::size_t i = 0; i < a.voxels.size(); ++i) {
    EXPECT_EQ(a.voxels[i].voxel, b.voxels[i].voxel) << "voxel " << i;
    EXPECT_EQ(a.voxels[i].dt, b.voxels[i].dt) << "voxel " << i;
    EXPECT_EQ(a.voxels[i].cmb, b.voxels[i].cmb) << "voxel " << i;
  }
  EXPECT_EQ(a.thinness, b.thinness);
  EXPECT_EQ(a.metric.kind, b.metric.kind);
}

std::vector<std::string> stages(const Timings& t) {
  std::vector<std::string> s;
  for (const auto& [name, seconds] : t.items()) s.push_back(name);
  return s;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Skeletonize, FromAFileEqualsTheStagesByHandOnTheChamferMetric) {
  const Mask insect = generate_insect().mask;
  TempFile f("insect.nrrd");
  write_volume(f.path, insect);
  Timings t;
  const Skeleton s = skeleton_from_source({.path = f.path.string()}, {.thinness = 2.0}, null_progress(), &t);
  const ChamferField field = chamfer_field(insect, Metric::for_grid(MetricKind::chamfer, insect.geometry()).weights);
  expect_same(s, extract_skeleton(field, {.thinness = 2.0}));
  EXPECT_EQ(stages(t), (std::vector<std::string>{"read", "segment", "distance", "skeleton"}));
}

TEST(Skeletonize, EuclideanOnAnisotropicSpacingEqualsTheStagesByHand) {
  Mask m = fixtures::ball_mask(21, 8.5);
  m.geometry().spacing = {0.8, 0.8, 1.6};
  const Skeleton s = skeleton_from_mask(m, {.metric = MetricKind::euclidean});
  EXPECT_EQ(s.metric.kind, MetricKind::euclidean);
  expect_same(s, extract_skeleton(euclidean_field(m), {.metric = MetricKind::euclidean}));
}

TEST(Skeletonize, TheRuleSegmentsAGreyVolume) {
  Grid<float> v(fixtures::dims(20, 20, 20), 10.f);
  for (int k = 5; k < 15; ++k)
    for (int j = 5; j < 15; ++j)
      for (int i = 5; i < 15; ++i) v(i, j, k) = 200.f;
  Mask cube(v.geometry(), 0);
  for (int k = 5; k < 15; ++k)
    for (int j = 5; j < 15; ++j)
      for (int i = 5; i < 15; ++i) cube(i, j, k) = 1;
  const Skeleton s = skeleton_from_grid(AnyGrid(v), SegmentRule::threshold(100), {.lossless = true});
  expect_same(s, skeleton_from_mask(cube, {.lossless = true}));
  EXPECT_EQ(s.object_voxels, 1000u);
}

TEST(Skeletonize, AnEmptyObjectNamesTheInput) {
  TempFile f("empty.nrrd");
  write_volume(f.path, Mask(fixtures::dims(8, 8, 8), 0));
  const std::string want = "'" + f.path.string() + "': the object is empty";
  EXPECT_NE(error_of([&] { (void)mask_from_source({.path = f.path.string()}); }).find(want), std::string::npos);
  EXPECT_NE(error_of([&] { (void)skeleton_from_source({.path = f.path.string()}, {}); }).find(want), std::string::npos);
  EXPECT_NE(error_of([&] { (void)skeleton_from_mask(Mask(fixtures::dims(4, 4, 4), 0), {}, null_progress(), nullptr,
                                                    "scan.nii"); })
                .find("'scan.nii': the object is empty"),
            std::string::npos);
}

TEST(Skeletonize, NoSkeletalVoxelAndABadThinnessAreRefused) {
  // A lone voxel has DT 3 and no object neighbour: its score is 26*3 = 78 chamfer units, so it
  // passes any TP below 78/26 = 3 and none above.
  Mask dot(fixtures::dims(5, 5, 5), 0);
  dot(2, 2, 2) = 1;
  EXPECT_EQ(skeleton_from_mask(dot, {.thinness = 2.9}).voxels.size(), 1u);
  EXPECT_NE(error_of([&] { (void)skeleton_from_mask(dot, {.thinness = 3.5}); }).find("no voxel passes thinness"),
            std::string::npos);
  EXPECT_THROW((void)skeleton_from_mask(dot, {.thinness = 5.0}), InvalidArgument);  // at or above 106/26
  EXPECT_THROW((void)skeleton_from_mask(dot, {.thinness = -1.0}), InvalidArgument);
}

TEST(Skeletonize, ATreeFileIsReadAsItIs) {
  const SkeletonTree tree = fixtures::chain(9);
  TempFile f("tree.json");
  write_tree(f.path, tree);
  ASSERT_TRUE(is_tree_file(f.path.string()));
  EXPECT_FALSE(is_tree_file("scan.nrrd"));
  EXPECT_FALSE(is_tree_file(".json"));
  Timings t;
  const SkeletonTree back = tree_from_source({.path = f.path.string()}, {}, {}, null_progress(), &t);
  ASSERT_EQ(back.nodes.size(), tree.nodes.size());
  for (std::size_t i = 0; i < tree.nodes.size(); ++i) EXPECT_EQ(back.nodes[i].parent, tree.nodes[i].parent);
  EXPECT_EQ(stages(t), std::vector<std::string>{"read"});
}

TEST(Skeletonize, TheTreeOfAVolumeFileIsTheTreeOfItsSkeleton) {
  const Mask insect = generate_insect().mask;
  TempFile f("insect-tree.nrrd");
  write_volume(f.path, insect);
  Timings t;
  const SkeletonTree tree = tree_from_source({.path = f.path.string()}, {}, {.alpha = 0.8}, null_progress(), &t);
  const SkeletonTree want = build_skeleton_tree(skeleton_from_mask(insect, {}), {.alpha = 0.8});
  ASSERT_EQ(tree.nodes.size(), want.nodes.size());
  EXPECT_EQ(tree.root, want.root);
  EXPECT_EQ(tree.total_weight, want.total_weight);
  for (std::size_t i = 0; i < want.nodes.size(); ++i) {
    EXPECT_EQ(tree.nodes[i].voxel, want.nodes[i].voxel);
    EXPECT_EQ(tree.nodes[i].parent, want.nodes[i].parent);
  }
  EXPECT_EQ(stages(t).back(), "tree");
}

// The call the README shows a program making, on a NIfTI file of a CT-like grey volume.
TEST(Skeletonize, TheReadmeExample) {
  const Mask insect = generate_insect().mask;
  Grid<std::int16_t> ct(insect.geometry(), -1000);
  for (std::size_t i = 0; i < insect.size(); ++i)
    if (insect.data()[i]) ct.data()[i] = 700;
  TempFile f("scan.nii.gz");
  write_volume(f.path, ct);
  const std::string path = f.path.string();

  voxrig::Timings t;
  const voxrig::SkeletonTree tree = voxrig::tree_from_source(
      {.path = path, .rule = voxrig::SegmentRule::threshold(226)},
      {.thinness = 2.0}, {.alpha = 0.9}, voxrig::null_progress(), &t);

  const SkeletonTree want = build_skeleton_tree(skeleton_from_mask(insect, {.thinness = 2.0}), {.alpha = 0.9});
  EXPECT_EQ(tree.nodes.size(), want.nodes.size());
  EXPECT_EQ(tree.total_weight, want.total_weight);
  EXPECT_GT(t.get("read"), 0.0);
}
