// Every label at once: each label's tree (and rig) equal node for node to that label segmented and
// skeletonised alone, on seeded random label maps of every integer type, both metrics, isotropic
// and not; the label folder; the selection syntax; and the refusals.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <set>
#include <string>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/neurites.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// Voronoi cells of `cells` random seeds, numbered first + step * i, cut to a ball (0 outside),
// plus a two-piece label (two separate cubes) and a label on the grid's border.
template <class T>
Grid<T> voronoi(Index3 dims, int cells, unsigned seed, long first, long step, std::array<double, 3> spacing = {1, 1, 1}) {
  Geometry g;
  g.dims = dims;
  g.spacing = spacing;
  g.origin = {-3.5, 2.25, 10};
  Grid<T> out(g);
  std::mt19937 rng(seed);
  std::vector<Vec3> seeds;
  for (int c = 0; c < cells; ++c)
    seeds.emplace_back(std::uniform_real_distribution<double>(0, dims[0])(rng),
                       std::uniform_real_distribution<double>(0, dims[1])(rng),
                       std::uniform_real_distribution<double>(0, dims[2])(rng));
  const Vec3 centre(dims[0] / 2.0, dims[1] / 2.0, dims[2] / 2.0);
  const double r = 0.45 * std::min({dims[0], dims[1], dims[2]});
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) {
        const Vec3 p(i, j, k);
        if ((p - centre).norm() > r) continue;
        int best = 0;
        for (int c = 1; c < cells; ++c)
          if ((p - seeds[std::size_t(c)]).squaredNorm() < (p - seeds[std::size_t(best)]).squaredNorm()) best = c;
        out(i, j, k) = T(first + step * best);
      }
  const T two = T(first + step * cells), edge = T(first + step * (cells + 1));
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) out(i, j, k) = two, out(dims[0] - 1 - i, dims[1] - 1 - j, k) = two;
  for (int k = 0; k < dims[2]; ++k)
    for (int i = 4; i < 8; ++i) out(i, 0, k) = edge, out(i, 1, k) = edge;
  return out;
}

void expect_same_tree(const SkeletonTree& a, const SkeletonTree& b, const std::string& what) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size()) << what;
  EXPECT_EQ(a.grid, b.grid) << what;
  EXPECT_EQ(a.roots, b.roots) << what;
  EXPECT_EQ(a.root, b.root) << what;
  EXPECT_EQ(a.total_weight, b.total_weight) << what;
  EXPECT_EQ(a.object_voxels, b.object_voxels) << what;
  for (std::size_t n = 0; n < a.nodes.size(); ++n) {
    EXPECT_EQ(a.nodes[n].voxel, b.nodes[n].voxel) << what << " node " << n;
    EXPECT_EQ(a.nodes[n].position, b.nodes[n].position) << what << " node " << n;
    EXPECT_EQ(a.nodes[n].dt, b.nodes[n].dt) << what << " node " << n;
    EXPECT_EQ(a.nodes[n].parent, b.nodes[n].parent) << what << " node " << n;
    EXPECT_EQ(a.nodes[n].cmb, b.nodes[n].cmb) << what << " node " << n;
    EXPECT_EQ(a.nodes[n].bridge, b.nodes[n].bridge) << what << " node " << n;
  }
  ASSERT_EQ(a.rig.has_value(), b.rig.has_value()) << what;
  if (a.rig) {
    ASSERT_EQ(a.rig->joints.size(), b.rig->joints.size()) << what;
    for (std::size_t j = 0; j < a.rig->joints.size(); ++j) {
      EXPECT_EQ(a.rig->joints[j].name, b.rig->joints[j].name) << what;
      EXPECT_EQ(a.rig->joints[j].node, b.rig->joints[j].node) << what;
    }
    EXPECT_EQ(a.rig->cuts, b.rig->cuts) << what;
  }
}

// The tree (or rig) of label L segmented alone on the whole grid.
SkeletonTree alone(const AnyGrid& v, std::int64_t label, const LabelMapOptions& opt) {
  const Mask m = segment(v, SegmentRule::label(double(label)));
  if (!opt.rig) return build_skeleton_tree(skeleton_from_mask(m, opt.skeleton), opt.tree);
  const ResolvedSkeleton so = opt.skeleton.resolve(m.geometry());
  const ObjectField f = field_from_mask(m, so);
  const SkeletonTree tree = build_skeleton_tree(skeleton_from_field(f, so), opt.tree);
  const RestObject obj = rest_object(f);
  return build_rig(tree, *opt.rig, &obj);
}

void check_all_equal(const AnyGrid& v, const LabelMapOptions& opt, const std::string& what) {
  const auto trees = label_trees(v, opt);
  const auto counts = label_counts(v);
  ASSERT_TRUE(counts);
  std::size_t expected = 0;
  for (const auto& c : *counts) expected += c.label != 0;
  ASSERT_EQ(trees.size(), expected) << what;
  for (const auto& [label, t] : trees) {
    ASSERT_TRUE(t.skipped.empty()) << what << " label " << label << ": " << t.skipped;
    expect_same_tree(t.tree, alone(v, label, opt), what + " label " + std::to_string(label));
    EXPECT_EQ(t.nodes, t.tree.nodes.size());
    EXPECT_EQ(t.pieces, count_components(segment(v, SegmentRule::label(double(label))))) << what << " label " << label;
  }
}

}  // namespace

TEST(LabelTrees, EachLabelEqualsItsOwnSkeletonOnEveryIntegerType) {
  LabelMapOptions opt;
  check_all_equal(AnyGrid(voronoi<std::uint8_t>({30, 26, 22}, 9, 1, 1, 1)), opt, "uint8");
  check_all_equal(AnyGrid(voronoi<std::uint16_t>({28, 30, 24}, 11, 2, 1000, 7)), opt, "uint16");
  check_all_equal(AnyGrid(voronoi<std::uint32_t>({26, 24, 30}, 8, 3, 100000, 100003)), opt, "uint32");
  check_all_equal(AnyGrid(voronoi<std::int16_t>({24, 24, 24}, 7, 4, -20, 3)), opt, "int16 with negative labels");
  check_all_equal(AnyGrid(voronoi<std::int32_t>({24, 22, 26}, 7, 5, -70000, 9000)), opt, "int32");
}

TEST(LabelTrees, EqualOnEuclideanAnisotropicLosslessAndCulled) {
  const AnyGrid v(voronoi<std::uint16_t>({30, 28, 18}, 10, 6, 1, 2, {0.8, 0.8, 2.0}));
  LabelMapOptions opt;
  opt.skeleton.metric = MetricKind::euclidean;
  check_all_equal(v, opt, "euclidean 0.8x0.8x2");
  opt.skeleton.metric = MetricKind::chamfer;
  check_all_equal(v, opt, "anisotropic chamfer");
  opt.skeleton.lossless = true;
  check_all_equal(v, opt, "lossless chamfer");
  opt.skeleton.metric = MetricKind::euclidean;
  check_all_equal(v, opt, "lossless euclidean");
  opt.skeleton.lossless = false;
  opt.tree.cull_distance = 3.0;
  opt.tree.alpha = 0.5;
  check_all_equal(v, opt, "culled, alpha 0.5");
}

TEST(LabelTrees, RigsEqualEachLabelsOwnRig) {
  const AnyGrid v(voronoi<std::uint8_t>({34, 30, 26}, 8, 7, 2, 5));
  LabelMapOptions opt;
  opt.rig = RigOptions{};
  check_all_equal(v, opt, "rig");
  opt.rig->blend = false;
  opt.rig->bones = 3;
  opt.skeleton.metric = MetricKind::euclidean;
  check_all_equal(v, opt, "rigid euclidean rig of 3 bones");
}

TEST(LabelTrees, BoxesCountsAndPieces) {
  const auto g = voronoi<std::uint8_t>({30, 26, 22}, 6, 8, 10, 10);
  const AnyGrid v(g);
  const auto entries = label_entries(v);
  const auto counts = *label_counts(v);
  ASSERT_EQ(entries.size() + 1, counts.size());  // 0 is not a label
  for (std::size_t i = 0; i < entries.size(); ++i) {
    EXPECT_EQ(double(entries[i].label), counts[i + 1].label);
    EXPECT_EQ(entries[i].voxels, counts[i + 1].voxels);
    const auto box = bounding_box(segment(v, SegmentRule::label(double(entries[i].label))));
    ASSERT_TRUE(box);
    EXPECT_EQ(entries[i].box.lo, box->lo);
    EXPECT_EQ(entries[i].box.hi, box->hi);
  }
  const auto trees = label_trees(v, {});
  EXPECT_EQ(trees.at(70).pieces, 2u);  // the two cubes
  EXPECT_EQ(trees.at(70).tree.components(), 1u);  // one tree spans them
  EXPECT_EQ(trees.at(80).entry.box.lo[1], 0);  // on the border
}

TEST(LabelTrees, SelectionPicksSomeAndRefusesAbsentLabels) {
  const AnyGrid v(voronoi<std::uint16_t>({24, 24, 24}, 6, 9, 3, 3));  // labels 3, 6, ..., 18, 21, 24
  LabelMapOptions opt;
  opt.labels = LabelSet::parse("3,7-12,24");
  const auto t = label_trees(v, opt);
  std::set<std::int64_t> got;
  for (const auto& [l, _] : t) got.insert(l);
  EXPECT_EQ(got, (std::set<std::int64_t>{3, 9, 12, 24}));
  opt.labels = LabelSet::parse("3,5");
  try {
    label_trees(v, opt);
    FAIL() << "an absent label was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("(5)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("8 labels from 3 to 24"), std::string::npos) << e.what();
  }
  opt.labels = LabelSet::parse("100-200");
  EXPECT_THROW(label_trees(v, opt), InvalidArgument);
}

// Pieces from the runs against the voxel-by-voxel count, on speckled labels (many pieces, diagonal
// contacts, pieces touching only at a corner).
TEST(LabelTrees, PiecesMatchTheComponentCount) {
  Geometry g;
  g.dims = {23, 19, 17};
  Grid<std::uint8_t> v(g);
  std::mt19937 rng(21);
  for (std::size_t i = 0; i < v.size(); ++i) v.data()[i] = std::uint8_t(rng() % 100 < 30 ? 1 + rng() % 3 : 0);
  const auto t = label_trees(AnyGrid(v), {});
  for (const auto& [label, lt] : t) {
    EXPECT_EQ(lt.pieces, count_components(segment(AnyGrid(v), SegmentRule::label(double(label))))) << label;
    EXPECT_GT(lt.pieces, 1u);
  }
}

TEST(LabelTrees, Refusals) {
  Geometry g;
  g.dims = {8, 8, 8};
  Grid<float> f(g, 1.0f);
  try {
    label_trees(AnyGrid(f), {});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("float32"), std::string::npos) << e.what();
  }
  Grid<std::uint16_t> many(g);
  for (std::size_t i = 0; i < many.size(); ++i) many.data()[i] = std::uint16_t(i + 1);  // 512 labels
  LabelMapOptions opt;
  opt.max_labels = 511;
  EXPECT_THROW(label_trees(AnyGrid(many), opt), InvalidArgument);
  opt.max_labels = 512;
  EXPECT_EQ(label_trees(AnyGrid(many), opt).size(), 512u);
  EXPECT_THROW(label_trees(AnyGrid(Grid<std::uint8_t>(g)), {}), InvalidData);  // background only
  opt.max_labels = 0;
  EXPECT_THROW(opt.validate(), InvalidArgument);
}

TEST(LabelTrees, ALabelWithNoSkeletalVoxelIsSkippedWithTheReason) {
  Geometry g;
  g.dims = {17, 17, 17};
  Grid<std::uint8_t> v(g);
  for (int k = 0; k < 17; ++k)
    for (int j = 0; j < 17; ++j)
      for (int i = 0; i < 17; ++i) v(i, j, k) = (i - 8) * (i - 8) + (j - 8) * (j - 8) + (k - 8) * (k - 8) <= 36;  // a ball
  v(0, 16, 16) = 2;  // one voxel: score 26 * 3 = 78, not above 26 * 3
  LabelMapOptions opt;
  opt.skeleton.thinness = 3.0;
  const auto t = label_trees(AnyGrid(v), opt);
  EXPECT_TRUE(t.at(1).skipped.empty()) << t.at(1).skipped;
  EXPECT_NE(t.at(2).skipped.find("no voxel passes thinness"), std::string::npos) << t.at(2).skipped;
  EXPECT_TRUE(t.at(2).tree.nodes.empty());
}

TEST(LabelSet, Syntax) {
  const LabelSet s = LabelSet::parse("3, 7-12,-5,-9--7");
  for (std::int64_t l : {3, 7, 10, 12, -5, -9, -8, -7}) EXPECT_TRUE(s.contains(l)) << l;
  for (std::int64_t l : {2, 4, 6, 13, -6, -10, 0}) EXPECT_FALSE(s.contains(l)) << l;
  for (const char* bad : {"", "7-", "a", "3,,4", "12-7", "1.5", "3;4"}) EXPECT_THROW(LabelSet::parse(bad), InvalidArgument) << bad;
}

TEST(LabelFolder, WritesEveryLabelAndReadsBack) {
  fixtures::TempDir tmp("labels");
  const AnyGrid v(voronoi<std::uint16_t>({26, 24, 22}, 7, 10, 5, 5));
  const fs::path dir = tmp / "out";
  Timings t;
  const LabelFolder w = write_label_folder(dir, v, {}, null_progress(), &t);
  EXPECT_GT(t.get("skeletons"), 0);
  EXPECT_GT(t.get("write"), 0);
  ASSERT_TRUE(is_label_folder(dir));
  const LabelFolder r = read_label_folder(dir);
  ASSERT_EQ(r.labels.size(), w.labels.size());
  for (std::size_t i = 0; i < r.labels.size(); ++i) {
    EXPECT_EQ(r.labels[i].entry.label, w.labels[i].entry.label);
    EXPECT_EQ(r.labels[i].entry.voxels, w.labels[i].entry.voxels);
    EXPECT_EQ(r.labels[i].nodes, w.labels[i].nodes);
    EXPECT_EQ(r.labels[i].pieces, w.labels[i].pieces);
    const SkeletonTree tree = read_label_tree(r, r.labels[i]);
    expect_same_tree(tree, alone(v, r.labels[i].entry.label, {}), "folder label " + std::to_string(r.labels[i].entry.label));
  }
  // No staging is left, and every file is one of the index's.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    ++files;
    EXPECT_EQ(e.path().extension(), ".json") << e.path();
  }
  EXPECT_EQ(files, r.labels.size() + 1);
}

TEST(LabelFolder, ARefusedRunLeavesNoFolder) {
  fixtures::TempDir tmp("labels");
  const AnyGrid v(voronoi<std::uint8_t>({16, 16, 16}, 4, 11, 1, 1));
  LabelMapOptions opt;
  opt.labels = LabelSet::parse("99");
  EXPECT_THROW(write_label_folder(tmp / "never", v, opt), InvalidArgument);
  EXPECT_FALSE(fs::exists(tmp / "never"));
  Geometry g;
  g.dims = {4, 4, 4};
  EXPECT_THROW(write_label_folder(tmp / "float", AnyGrid(Grid<double>(g, 1.0)), {}), InvalidArgument);
  EXPECT_FALSE(fs::exists(tmp / "float"));
  EXPECT_THROW(read_label_folder(tmp / "none"), IoError);
}

// ---- Tiles, centrelines, dust ------------------------------------------------------------------

TEST(LabelTrees, SharedFieldLabelsEqualTheirOwnBoxOnNeuriteMaps) {
  // One DT for every label against each label's own box: touching tubes, somata up to radius 8,
  // cut ends at the faces; isotropic (<3,4,5>) and anisotropic (a chamfer of other weights) grids.
  for (unsigned seed : {1u, 2u}) {
    Grid<std::uint32_t> g = generate_neurites({.size = 48, .cells = 30, .seed = seed});
    if (seed == 2) g.geometry().spacing = {1.0, 1.0, 1.25};
    const AnyGrid v(g);
    for (const bool centerline : {false, true}) {
      LabelMapOptions shared, boxes;
      boxes.shared_field = false;
      if (centerline) shared.centerline = CenterlineTreeOptions{}, boxes.centerline = CenterlineTreeOptions{};
      const auto a = label_trees(v, shared), b = label_trees(v, boxes);
      ASSERT_EQ(a.size(), b.size());
      for (const auto& [label, t] : a) {
        const LabelTree& o = b.at(label);
        ASSERT_EQ(t.skipped, o.skipped) << "label " << label;
        EXPECT_EQ(t.skeletal_voxels, o.skeletal_voxels) << "label " << label;
        if (t.skipped.empty())
          expect_same_tree(t.tree, o.tree, "seed " + std::to_string(seed) + " centreline " + std::to_string(centerline) + " label " + std::to_string(label));
      }
    }
    // And the shared field equals each label alone, on one of the maps.
    if (seed == 1)
      for (const auto& [label, t] : label_trees(v, {}))
        if (t.skipped.empty()) expect_same_tree(t.tree, alone(v, label, {}), "alone " + std::to_string(label));
  }
}

namespace {

// Per label: whether every centreline node lies on a voxel of its own label, and the fraction of
// its voxels within 2 x the nearest node's radius + 3 voxels of it (brute force).
struct Quality {
  bool inside = true;
  double covered = 0;
};
Quality quality(const Grid<std::uint32_t>& v, std::int64_t label, const SkeletonTree& t) {
  Quality q;
  const double mm = t.metric.unit_mm(t.grid);
  for (const TreeNode& n : t.nodes) q.inside &= v(n.voxel[0], n.voxel[1], n.voxel[2]) == std::uint32_t(label);
  std::size_t all = 0, near = 0;
  for (int k = 0; k < v.nz(); ++k)
    for (int j = 0; j < v.ny(); ++j)
      for (int i = 0; i < v.nx(); ++i) {
        if (v(i, j, k) != std::uint32_t(label)) continue;
        ++all;
        double best = 1e300, r = 0;
        for (const TreeNode& n : t.nodes) {
          const double d = (n.position - Vec3(i, j, k)).norm();
          if (d < best) best = d, r = n.dt * mm;
        }
        near += best <= 2 * r + 3;
      }
  q.covered = all ? double(near) / double(all) : 1.0;
  return q;
}

}  // namespace

TEST(LabelCenterlines, NodesInsideTheirLabelAndCoveringIt) {
  const Grid<std::uint32_t> g = generate_neurites({.size = 64, .cells = 40, .seed = 7});
  const AnyGrid v(g);
  LabelMapOptions opt;
  opt.centerline = CenterlineTreeOptions{};
  const auto lines = label_trees(v, opt);
  const auto trees = label_trees(v, {});
  ASSERT_GT(lines.size(), 20u);
  double sum = 0, worst = 1;
  std::size_t nodes = 0, tree_nodes = 0;
  for (const auto& [label, t] : lines) {
    ASSERT_TRUE(t.skipped.empty()) << label << ": " << t.skipped;
    // One root per piece: a centreline per piece, every piece (dust 0) has one.
    EXPECT_EQ(t.tree.roots.size(), t.pieces) << "label " << label;
    const Quality q = quality(g, label, t.tree);
    EXPECT_TRUE(q.inside) << "label " << label;
    sum += q.covered, worst = std::min(worst, q.covered);
    nodes += t.nodes, tree_nodes += trees.at(label).nodes;
    for (std::size_t i = 0; i < t.tree.nodes.size(); ++i) {
      const int p = t.tree.nodes[i].parent;
      if (p >= 0) {
        EXPECT_LT(p, int(i)) << "parents come first";
      }
    }
  }
  EXPECT_GE(sum / double(lines.size()), 0.95);
  EXPECT_GE(worst, 0.80);
  EXPECT_LT(nodes * 2, tree_nodes) << "a centreline is a fraction of the dense tree";
}

TEST(LabelCenterlines, DustDropsSmallLabelsAndPieces) {
  const AnyGrid v(generate_neurites({.size = 48, .cells = 30, .seed = 3}));
  LabelMapOptions opt;
  opt.centerline = CenterlineTreeOptions{};
  opt.dust = 200;
  const auto lines = label_trees(v, opt);
  std::size_t dusty = 0;
  for (const auto& [label, t] : lines) {
    if (t.entry.voxels < 200) {
      ++dusty;
      EXPECT_NE(t.skipped.find("dust"), std::string::npos) << t.skipped;
      continue;
    }
    if (t.pieces == t.dust_pieces) {  // a label of many specks, each under the threshold
      EXPECT_NE(t.skipped.find("every piece is under --dust 200"), std::string::npos) << t.skipped;
      continue;
    }
    ASSERT_TRUE(t.skipped.empty()) << t.skipped;
    EXPECT_EQ(t.tree.roots.size(), t.pieces - t.dust_pieces) << "label " << label;
  }
  EXPECT_GT(dusty, 0u);
  LabelMapOptions bad = opt;
  bad.skeleton.lossless = true;
  EXPECT_THROW(label_trees(v, bad), InvalidArgument);
  bad = opt;
  bad.rig = RigOptions{};
  EXPECT_THROW(label_trees(v, bad), InvalidArgument);
}

TEST(LabelFolder, SwcFilesReadBackAsTheirCenterlines) {
  fixtures::TempDir tmp("labels");
  const AnyGrid v(generate_neurites({.size = 40, .cells = 16, .seed = 5}));
  LabelMapOptions opt;
  opt.centerline = CenterlineTreeOptions{};
  const fs::path dir = tmp / "swc";
  const LabelFolder w = write_label_folder(dir, v, opt);
  const LabelFolder r = read_label_folder(dir);
  EXPECT_TRUE(r.swc);
  const auto lines = label_trees(v, opt);
  for (const LabelTree& l : r.labels) {
    if (!l.skipped.empty()) continue;
    const SkeletonTree back = read_label_tree(r, l);
    const SkeletonTree& made = lines.at(l.entry.label).tree;
    ASSERT_EQ(back.nodes.size(), made.nodes.size());
    for (std::size_t i = 0; i < back.nodes.size(); ++i) {
      EXPECT_EQ(back.nodes[i].voxel, made.nodes[i].voxel);
      EXPECT_EQ(back.nodes[i].parent, made.nodes[i].parent);
      EXPECT_NEAR(back.nodes[i].dt, made.nodes[i].dt, 1e-6);
    }
    EXPECT_EQ(back.roots, made.roots);
  }
}
