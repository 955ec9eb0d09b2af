#pragma once
// Skeletal voxels by the thinness parameter, and the lossless (centres of maximal balls) mode,
// on any metric of metric.hpp (docs/method.md, "Skeletal voxels").
//
// For an object voxel p, MNT(p) = (1/26) sum over its 26 neighbours of DT (0 outside O and the
// grid); p is skeletal iff MNT(p) < DT(p) - TP, evaluated exactly as the integer score
// 26*DT(p) - sum DT(q) > 26*TP [gagvani1998, Condition 1]. TP is in chamfer units, in
// [0, 106/26): 106/26 is the score of a ball's centre, the largest possible.
//
// Lossless mode adds the centres of maximal balls of the chamfer DT, found with the local
// lookup-table test of Remy & Thiel [remy2002] for <3,4,5>: p is not a CMB iff a 26-neighbour q
// has DT(q) >= DT(p) + w(q-p), where a DT of 3 counts as 1 (a radius-3 strict ball holds only
// its centre). The test never drops a true CMB, so regrowth from the result is exactly O.
//
// Any metric: the same rule holds with TP in the DT's unit (chamfer units, or mm for the
// Euclidean DT); the score 26*DT - sum is at most the sum of the 26 step lengths (the DT is
// 1-Lipschitz), so TP must stay below Metric::max_thinness(). Lossless mode on other chamfer
// masks: p's strict ball is inside a neighbour q's when r_eff(p) + N(q - p) < DT(q) (r_eff the
// largest cost a strict ball of radius DT(p) holds), and such p are dropped (Remy & Thiel's test
// is this rule for <3,4,5>). On the Euclidean DT it keeps the reduced discrete medial axis
// (euclidean_medial_axis: the centres that hold some object voxel with the largest power
// [coeurjolly2007]). For every metric but <3,4,5> a verifying fill then adds any object voxel the
// kept balls miss (floating-point ties only; it keeps "regrowth == O" unconditional).
//
// Complexity: O(N) time over the object's bounding box, parallel over z slabs (TBB); memory
// 4 bytes a voxel of the box for the score when it is kept. Output order is raster (k, j, i), so
// it is identical for any thread count.
// Deviation from the paper: the lossless mode is ours; the paper's skeleton is lossy.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"

namespace voxrig {

/// 106/26, the thinness score of a ball's centre: TP must stay below it (<3,4,5>).
inline constexpr double kMaxThinness = 106.0 / 26.0;

struct ResolvedSkeleton;

struct SkeletonOptions {
  /// TP in the DT's unit: chamfer units, [0, Metric::max_thinness()) (106/26 for <3,4,5>), or
  /// mm for the Euclidean metric. Unset: Metric::default_thinness() (2 chamfer units, or 2/3 of
  /// the smallest spacing).
  std::optional<double> thinness;
  bool lossless = false;  // also keep every centre of a maximal ball: regrowth == O exactly
  MetricKind metric = MetricKind::chamfer;  // chamfer weights follow the grid's spacing
  DistanceMethod method = DistanceMethod::two_pass;  // chamfer only
  /// Throws InvalidArgument when thinness is negative or not finite: the check that needs no
  /// grid, made before a file is read.
  void validate() const;
  /// The one check of these options where they enter the library: validate(), then TP for
  /// metric m (its default when unset), InvalidArgument stating the bound when TP >=
  /// m.max_thinness(). Every step below takes the result and checks nothing again.
  ResolvedSkeleton resolve(const Metric& m) const;
  /// The same on the metric `metric` names for `grid` (chamfer weights follow its spacing).
  ResolvedSkeleton resolve(const Geometry& grid) const;
};

/// SkeletonOptions checked and resolved for one metric: what the skeleton steps take. Made by
/// SkeletonOptions::resolve(). It has no default constructor and is not an aggregate, so braced
/// options (`{}` and `{.thinness = 2}`) always mean SkeletonOptions.
struct ResolvedSkeleton {
  ResolvedSkeleton(const Metric& m, double tp, bool ll, DistanceMethod dm)
      : metric(m), thinness(tp), lossless(ll), method(dm) {}
  Metric metric;          // the DT's metric, on the grid
  double thinness = 2.0;  // TP in the metric's unit, in [0, metric.max_thinness())
  bool lossless = false;
  DistanceMethod method = DistanceMethod::two_pass;  // chamfer only
  /// The options that resolve to this (thinness set).
  SkeletonOptions options() const {
    return {.thinness = thinness, .lossless = lossless, .metric = metric.kind, .method = method};
  }
};

struct SkeletalVoxel {
  Index3 voxel;   // full-grid index
  double dt;      // radius in the DT's unit (an integer for chamfer metrics)
  double score;   // 26*DT - sum of the 26 neighbours' DT (26 * (DT - MNT)); integer for chamfer
  bool cmb;       // a centre of a maximal ball (or a voxel the lossless check added)
};

struct Skeleton {
  Geometry grid;
  Metric metric;        // what dt and thinness are measured in
  double thinness = 2.0;
  bool lossless = false;
  std::size_t object_voxels = 0;
  std::size_t thinness_voxels = 0;  // voxels passing the TP test
  std::size_t cmb_voxels = 0;       // centres of maximal balls (counted in lossless mode only)
  std::vector<SkeletalVoxel> voxels;  // raster order (k, j, i)
};

/// Skeletal voxels of a precomputed field at the resolved TP (its metric is the field's: the
/// chamfer weights it was computed with, or the Euclidean metric).
Skeleton extract_skeleton(const ChamferField& field, const ResolvedSkeleton& opt, Progress& progress = null_progress());
Skeleton extract_skeleton(const EuclideanField& field, const ResolvedSkeleton& opt, Progress& progress = null_progress());
/// The same for options not yet resolved: resolved once on the field's metric (opt.metric is
/// ignored: the field says it). For the whole path from a mask, see skeleton_from_mask()
/// (pipeline/skeletonize.hpp).
Skeleton extract_skeleton(const ChamferField& field, const SkeletonOptions& opt = {},
                          Progress& progress = null_progress());
Skeleton extract_skeleton(const EuclideanField& field, const SkeletonOptions& opt = {},
                          Progress& progress = null_progress());

/// The metric of a field: its chamfer weights, or the Euclidean metric of its grid.
Metric metric_of(const ChamferField& field);
Metric metric_of(const EuclideanField& field);

/// An object and its distance transform on one metric, kept so that skeletons at many thinness
/// values (an editor's slider, a sweep) cost only the thinness test each.
struct ObjectField {
  Mask mask;
  Metric metric;
  std::size_t object_voxels = 0;
  ChamferField chamfer;      // chamfer metrics
  EuclideanField euclidean;  // the Euclidean metric
};

/// The DT of a mask on the resolved options' metric (opt.method for chamfer metrics); empty
/// fields for an empty object.
ObjectField distance_field(Mask mask, const ResolvedSkeleton& opt, Progress& progress = null_progress());

/// Skeletal voxels of an object's field (its metric must be opt's; else InvalidArgument).
Skeleton extract_skeleton(const ObjectField& field, const ResolvedSkeleton& opt, Progress& progress = null_progress());

/// The DT then the skeletal voxels of a mask: the options resolved once on its grid, then the
/// path above (distance_field, extract_skeleton), with no copy of the mask. An empty object or
/// skeleton is an empty result; skeleton_from_mask() (pipeline/skeletonize.hpp) is this path
/// with stage timings and errors for them.
Skeleton extract_skeleton(const Mask& mask, const SkeletonOptions& opt = {}, Progress& progress = null_progress());
/// The same for options already resolved (on the mask's metric).
Skeleton extract_skeleton(const Mask& mask, const ResolvedSkeleton& opt, Progress& progress = null_progress());

/// 26 * (DT - MNT) for every voxel of the full grid (0 on background): thresholding it at
/// 26*TP gives the skeleton for any TP, which is what a thinness slider needs.
Grid<std::int32_t> thinness_score(const ChamferField& field);

/// Whether object voxel (i,j,k) of the field is a centre of a maximal ball (local LUT test).
bool is_cmb(const ChamferField& field, int i, int j, int k);

}  // namespace voxrig
