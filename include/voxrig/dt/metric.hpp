#pragma once
// The metrics voxrig measures distances, radii and balls in (docs/method.md, "Metrics").
//
//  - chamfer345: Borgefors' <3,4,5> chamfer norm in index space, N(d) = 3a + b + c for the
//    sorted absolute offsets a >= b >= c; the DT is an integer in chamfer units (a face step is 3)
//    [borgefors1984]. The paper's metric and the default on isotropic grids.
//  - chamfer (anisotropic): the same 3x3x3 mask with 26 integer step weights that follow the
//    physical step lengths, w(d) = round(3 |S d|_2 / min(spacing)) (S = diag(spacing)), in units
//    of min(spacing)/3 mm. An isotropic grid gets exactly 3, 4, 5, so the rule only changes
//    anything where the spacing differs between axes. The distance between two lattice points is
//    the cheapest path of mask steps; the real-valued norm for moved (non-integer) ball centres is
//    the linear-programming relaxation of that path cost (a polyhedral norm, equal to 3a + b + c
//    for <3,4,5>).
//  - euclidean: EDT(p) = min over background q of |S (p - q)|_2, in mm, computed exactly from
//    squared distances [felzenszwalb2012].
//
// Every metric gives a DT that is 1-Lipschitz in its own length, so the thinness bound and the
// ball tests of the skeleton and the regrowth follow from the same definitions (see thinness.hpp
// and reconstruct.hpp).
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig {

enum class MetricKind { chamfer, euclidean };

/// "chamfer" | "euclidean"; throws InvalidArgument naming both.
MetricKind parse_metric_kind(std::string_view name);

/// Integer weights of the 26 steps of a 3x3x3 chamfer mask.
struct ChamferWeights {
  /// w[(dx+1) + 3(dy+1) + 9(dz+1)], 0 at the centre; symmetric under sign changes.
  std::array<int, 27> w{};

  static ChamferWeights borgefors345();
  /// The anisotropic rule above; isotropic spacing gives borgefors345().
  static ChamferWeights for_spacing(const std::array<double, 3>& spacing);

  int operator()(int dx, int dy, int dz) const { return w[std::size_t((dx + 1) + 3 * (dy + 1) + 9 * (dz + 1))]; }
  bool is345() const;
  int max_weight() const;
  /// (1/26) * sum of the 26 weights: the largest possible thinness score (106/26 for 3,4,5).
  double mean_step() const;
  /// The face, edge and vertex weights in the order the tree file lists them:
  /// [x, y, z, xy, xz, yz, xyz].
  std::array<int, 7> octant_weights() const;
  static ChamferWeights from_octant_weights(const std::array<int, 7>& o);
  bool operator==(const ChamferWeights&) const = default;
};

/// The polyhedral norm a chamfer mask induces on R^3 (the LP relaxation of the path cost):
/// N(d) = max over a few linear functionals y of y . |d|. Exact for <3,4,5> (3a + b + c).
class ChamferNorm {
 public:
  explicit ChamferNorm(const ChamferWeights& w);
  double operator()(double dx, double dy, double dz) const;

 private:
  std::vector<std::array<double, 3>> y_;
};

/// Path costs of the mask from the origin to every lattice offset of a box: the exact integer
/// distance the chamfer DT uses. Built by dynamic programming over the positive octant
/// (monotone paths suffice because the weights grow with the step's support).
class ChamferDistanceTable {
 public:
  ChamferDistanceTable() = default;
  /// Offsets with |d_a| <= ext[a].
  ChamferDistanceTable(const ChamferWeights& w, const Index3& ext);
  int operator()(int dx, int dy, int dz) const {
    dx = dx < 0 ? -dx : dx, dy = dy < 0 ? -dy : dy, dz = dz < 0 ? -dz : dz;
    return int(n_[std::size_t(dx) + std::size_t(ext_[0] + 1) * (std::size_t(dy) + std::size_t(ext_[1] + 1) * std::size_t(dz))]);
  }
  const Index3& extent() const { return ext_; }
  /// Largest path cost below `r` that some offset of the table attains (0 if none): a strict
  /// ball of radius r holds exactly the offsets with cost <= that value.
  int largest_below(int r) const;

 private:
  Index3 ext_{-1, -1, -1};
  std::vector<std::uint32_t> n_;
  std::vector<int> attained_;  // sorted distinct costs in the table
};

/// A metric with everything needed to measure in it.
struct Metric {
  MetricKind kind = MetricKind::chamfer;
  ChamferWeights weights = ChamferWeights::borgefors345();  // chamfer only
  std::array<double, 3> spacing{1, 1, 1};                   // mm; euclidean only

  /// <3,4,5> in index space: the paper's metric (and what every tree file before metrics said).
  static Metric chamfer345();
  /// The metric of `kind` for a grid: chamfer weights follow the spacing (3,4,5 when isotropic).
  static Metric for_grid(MetricKind kind, const Geometry& g);

  /// "chamfer345" (3,4,5 weights), "chamfer" (other weights) or "euclidean".
  std::string name() const;
  /// "chamfer" (integer chamfer units) or "mm".
  std::string dt_unit() const;
  /// Length of one DT unit in mm on grid g (index-space chamfer345 on an anisotropic grid uses
  /// the smallest spacing).
  double unit_mm(const Geometry& g) const;
  /// The largest thinness score (1/26) * sum over the 26 steps of their length: TP must stay below.
  double max_thinness() const;
  /// 2 chamfer units, or 2/3 of the smallest spacing (mm) for the Euclidean metric.
  double default_thinness() const;
  /// Length of the step (dx,dy,dz) in DT units.
  double step_length(int dx, int dy, int dz) const;
  bool operator==(const Metric&) const = default;
};

}  // namespace voxrig
