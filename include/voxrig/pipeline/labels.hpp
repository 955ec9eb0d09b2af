#pragma once
// Label maps (segmentations): every label's skeleton tree, or rig, at once.
//
// Computes, for each label L of an integer volume (0 is background), the skeleton tree that
// `voxrig skeleton VOLUME --label L` builds, node for node: the object {value == L}, its DT, its
// skeletal voxels and their exact MST (skeletonize.hpp), and optionally its rig (rig.hpp).
//
// How: one raster pass splits every row into runs of equal value and files each run under its
// label, with the label's voxel count and bounding box. With a chamfer metric (not lossless, no
// rig) one DT then serves every label: label_chamfer.hpp's field over the whole map, each label's
// own DT voxel for voxel, and one parallel pass of the thinness test over it; a label's skeletal
// voxels are read along its runs. Otherwise each label is rebuilt as a mask over its own box.
// Every DT of this library counts positions outside the grid as background, and outside its box a
// label has none of its voxels, so the DT, the thinness test and the centres of maximal balls
// computed on the box are those of the whole grid. Either way the skeletal voxels are in
// full-grid indexes before the tree is built, so the tree is the whole-grid one.
// A rig bridges through its object on the whole grid: its mask is then allocated for the whole
// grid but left as untouched zero pages outside the box, so it costs the box's memory.
// Labels run in parallel (TBB), largest box first. Memory: the runs (12 bytes a run), the shared
// field (2 bytes a voxel of the map, and a bit for the test) or a few boxes, never a copy per
// label. The shared field replaced per-label boxes and tiles: on a dense 512^3 cutout of long
// branching cells the boxes summed to over 200 times the grid.
//
// Centrelines (`centerline` set): each label's tree cut into its pieces, pruned and resampled
// (path/centerline_tree.hpp); a piece none of whose voxels passes the thinness (a thin speck)
// gets its deepest voxel as its one node, so every piece over the dust threshold has a root.
//
// Complexity: O(N) for the pass over N voxels and for the shared field and test, then per label
// O(V) for its V voxels (O(box) for the DT and the test on a box of its own), and O(S log^2 S)
// for the tree of its S skeletal voxels.
// Deviations: none in the results; the per-box work is an implementation choice (kimimaro
// crops per label the same way).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/path/centerline_tree.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// A set of labels written as "3,7-12,40": single labels and inclusive ranges.
class LabelSet {
 public:
  /// Throws InvalidArgument naming the bad part ("'7-' is not a label or a range A-B").
  static LabelSet parse(std::string_view text);
  bool contains(std::int64_t label) const;
  const std::vector<std::pair<std::int64_t, std::int64_t>>& ranges() const { return ranges_; }

 private:
  std::vector<std::pair<std::int64_t, std::int64_t>> ranges_;  // inclusive
};

struct LabelMapOptions {
  SkeletonOptions skeleton;        // as for one label (metric, thinness, lossless)
  TreeOptions tree;                // as for one label
  std::optional<RigOptions> rig;   // set: each label's rig instead of its plain tree
  /// Set: each label's centreline tree (path/centerline_tree.hpp: one root per piece, pruned and
  /// resampled), written as SWC; not with `rig` or a lossless skeleton.
  std::optional<CenterlineTreeOptions> centerline;
  /// Labels, and pieces (26-connected) of a label, under this many voxels get no skeleton: a
  /// label is listed as skipped, a piece's skeletal voxels are dropped. 0: none.
  std::uint64_t dust = 0;
  /// One DT for every label (see above) where the metric allows it and --max-memory has room for
  /// 2 bytes a voxel of the map; false: each label's own box (less memory for a few small labels
  /// in a large grid). The results are the same either way, as the tests check.
  bool shared_field = true;
  std::optional<LabelSet> labels;  // unset: every label present but 0
  std::size_t max_labels = 65535;  // more labels present than this is an error
  /// Throws InvalidArgument (the options' own checks, max_labels of 0).
  void validate() const;
};

/// A label of the map, from the one pass.
struct LabelEntry {
  std::int64_t label = 0;
  std::uint64_t voxels = 0;
  Box3 box;  // inclusive, full-grid voxels
};

/// One label's result.
struct LabelTree {
  LabelEntry entry;
  std::size_t pieces = 0;          // 26-connected components of the label's voxels
  std::size_t dust_pieces = 0;     // of them, under the dust threshold
  std::size_t skeletal_voxels = 0;
  std::size_t nodes = 0;           // of the tree
  std::size_t joints = 0;          // of the rig (0 without one)
  SkeletonTree tree;               // empty (no nodes) when skipped
  std::string skipped;             // why no tree: the error `skeleton --label L` gives
};

/// The labels of an integer volume other than 0, with voxel counts and boxes, in increasing
/// order. Throws InvalidArgument for a float volume and for more than `max_labels` labels.
std::vector<LabelEntry> label_entries(const AnyGrid& volume, std::size_t max_labels = 65535);

/// Skeleton trees (or rigs) of the selected labels. `sink` receives each label's result as it
/// finishes, from worker threads one at a time (never concurrently), in no set order; the
/// returned entries are the labels selected, in increasing order. A label whose skeleton fails
/// (InvalidData: nothing passes the thinness) comes with `skipped` set; cancellation and every
/// other error propagate. Stages in `timings`: "label_runs" (the pass), "skeletons" (the parallel
/// part, wall time). InvalidArgument when the selection names labels the volume does not hold,
/// or selects none.
std::vector<LabelEntry> label_trees(const AnyGrid& volume, const LabelMapOptions& opt,
                                    const std::function<void(LabelTree&&)>& sink, Progress& progress = null_progress(),
                                    Timings* timings = nullptr);

/// All of them at once, by label (what the Python module returns).
std::map<std::int64_t, LabelTree> label_trees(const AnyGrid& volume, const LabelMapOptions& opt,
                                               Progress& progress = null_progress(), Timings* timings = nullptr);

/// The same for the labels of `crop`, a part of a larger label map on `grid` whose voxel (0,0,0)
/// is the full-grid voxel `offset` (a chunked array's driver cuts each label's box out of its
/// chunks). Every step above depends on a label's voxels in its box alone, so a label whose box
/// lies wholly in the crop gets the tree label_trees() gives it on the whole map, bit for bit; a
/// label the crop cuts gets the tree of its part inside the crop. InvalidArgument when the crop
/// does not fit in `grid`.
std::map<std::int64_t, LabelTree> label_trees_in(const AnyGrid& crop, const Index3& offset, const Geometry& grid,
                                                  const LabelMapOptions& opt, Progress& progress = null_progress());

// ---- The label folder ----------------------------------------------------------------------------
// `voxrig skeleton LABELS --all-labels -o DIR/` (and `rig`) write DIR/label_<L>.json, one tree
// file per label (docs/tree-format.md), and DIR/labels.json:
//   {"format": "voxrig-labels", "version": 1, "grid": {...}, "metric": "chamfer345",
//    "thinness": 2, "alpha": 0.9, "lossless": false, "rig": false,
//    "labels": [{"label": 3, "voxels": 1234, "nodes": 56, "pieces": 1, "skeletal_voxels": 60,
//                "box": {"lo": [i,j,k], "hi": [i,j,k]}, "file": "label_3.json"}, ...]}
// A label without a tree has "nodes": 0, no "file", and "skipped": the reason. All files are
// staged and appear together, or none does. With centrelines the files are label_<L>.swc and
// the index adds "files": "swc", "centerline": {"significance", "step"}; every index has
// "files" ("json" or "swc") and "dust", and with a dust threshold each label "dust_pieces".

/// What a label folder holds (labels.json), trees not loaded.
struct LabelFolder {
  std::filesystem::path dir;
  std::vector<LabelTree> labels;  // trees empty; `skipped` as written
  bool rig = false;
  bool swc = false;     // label_<L>.swc centrelines (labels.json "files": "swc") instead of tree files
  Provenance header;    // the grid and metric (the SWC files' world coordinates and radii refer to them)
};

/// Runs label_trees() and writes the folder (stage "write" in `timings`, the labels' files as they
/// finish). Creates `dir` when missing. Throws what label_trees() throws, and IoError.
LabelFolder write_label_folder(const std::filesystem::path& dir, const AnyGrid& volume, const LabelMapOptions& opt,
                               Progress& progress = null_progress(), Timings* timings = nullptr);

/// Reads DIR/labels.json (InvalidData naming the place when it is malformed, IoError when absent).
LabelFolder read_label_folder(const std::filesystem::path& dir);
/// The tree of one label of a folder (its file, read and checked).
SkeletonTree read_label_tree(const LabelFolder& folder, const LabelTree& label);
/// True when `path` is a folder holding labels.json.
bool is_label_folder(const std::filesystem::path& path);

}  // namespace voxrig
