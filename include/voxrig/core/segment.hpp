#pragma once
// The segmentation rule that turns a grey volume into the object O (method §0), and small mask
// utilities (counting, bounding box).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig {

struct SegmentRule {
  enum class Mode { positive, threshold, label };
  Mode mode = Mode::positive;  // positive: value > 0; threshold: value >= value; label: == value
  double value = 0.0;          // the threshold T or the label L, in the volume's own units

  static SegmentRule positive() { return {}; }
  static SegmentRule threshold(double t) { return {Mode::threshold, t}; }
  static SegmentRule label(double l) { return {Mode::label, l}; }
  /// Throws InvalidArgument for a non-finite value.
  void validate() const;
};

/// O as a 0/1 mask with the input's geometry. O(N).
/// Throws InvalidData for a float volume holding NaN or infinite values (naming how many and the
/// first voxel) unless the rule is a threshold, which makes them background on purpose; and for a
/// label the volume does not hold (naming how many it holds, their range and some of them).
Mask segment(const AnyGrid& volume, const SegmentRule& rule = {});

/// The same, consuming the volume: a uint8 volume under a positive or threshold rule is turned
/// into the mask in place (no second buffer), any other is released once its mask is made, so
/// a caller that needs only the mask holds one buffer, not two. `volume` is left empty.
Mask segment(AnyGrid&& volume, const SegmentRule& rule = {});

/// The rule alone, without the checks above (for callers that made them).
Mask segment_values(const AnyGrid& volume, const SegmentRule& rule = {});

/// The distinct values of an integer volume with their voxel counts, in increasing order: the
/// labels of a label map. nullopt for a float volume, or when there are more than `max_labels`
/// distinct values (not a label map). O(N): a counting table for 8- and 16-bit voxels, a hash
/// map otherwise.
struct LabelCount {
  double label;
  std::uint64_t voxels;
};
std::optional<std::vector<LabelCount>> label_counts(const AnyGrid& volume, std::size_t max_labels = 100000);

/// "49 labels from 0 to 116: 0, 1, 2, 3, 4, 5, ..., 112, 113, 116" (at most `shown` of them).
std::string describe_labels(const std::vector<LabelCount>& labels, std::size_t shown = 12);

/// Non-finite samples of a volume (0 for integer types) and the first one in raster order.
struct NonFinite {
  std::size_t count = 0;
  Index3 first{-1, -1, -1};
};
NonFinite non_finite(const AnyGrid& volume);

/// Number of non-zero voxels. O(N).
std::size_t count_nonzero(const Mask& mask);

/// Number of connected components of the non-zero voxels, 26-connected (or 6-connected).
/// Union-find over the x-runs of the rows: O(N) to find the runs, near-linear in their number
/// after; memory proportional to the runs, not the grid.
std::size_t count_components(const Mask& mask, int connectivity = 26);

/// The connected components of a mask's non-zero voxels as a lookup: which component a voxel
/// belongs to. Built as count_components() is (x-runs and union-find), so it costs memory in
/// proportion to the runs; a lookup is a binary search in the voxel's row.
class ComponentMap {
 public:
  explicit ComponentMap(const Mask& mask, int connectivity = 26);
  std::size_t count() const { return count_; }
  /// The component of voxel v (0 .. count()-1, numbered in raster order of their first voxel),
  /// or nullopt when v is background or outside the grid.
  std::optional<std::size_t> label(const Index3& v) const;

 private:
  struct Run {
    int b, e;  // [b, e)
  };
  int ny_ = 0;
  std::vector<Run> runs_;
  std::vector<std::size_t> row_start_, label_;
  std::size_t count_ = 0;
};

/// Inclusive voxel bounding box of the non-zero voxels; nullopt for an empty mask.
struct Box3 {
  Index3 lo, hi;  // inclusive
};
std::optional<Box3> bounding_box(const Mask& mask);

/// Index of the first (last) non-zero byte of p[0..n), or n (-1) when all are zero. Eight bytes
/// at a time.
int first_nonzero(const std::uint8_t* p, int n);
int last_nonzero(const std::uint8_t* p, int n);

}  // namespace voxrig
