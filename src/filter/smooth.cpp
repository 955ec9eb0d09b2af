#include "voxrig/filter/smooth.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"

namespace voxrig {

void SmoothOptions::validate() const {
  skeleton.validate();
  if (min_radius && (!std::isfinite(*min_radius) || *min_radius < 0))
    throw InvalidArgument("--min-radius must be a finite number >= 0");
}

namespace {

// The object regrown from its skeletal voxels of radius above `floor`.
Mask regrow_thinner(const Mask& m, const ResolvedSkeleton& so, double floor, Progress& progress) {
  if (count_nonzero(m) == 0) return m;
  const Skeleton s = extract_skeleton(m, so, progress);
  std::vector<Ball> balls;
  for (const auto& v : s.voxels)
    if (v.dt > floor) balls.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), v.dt});
  return regrow(m.geometry(), balls, {.metric = s.metric}, progress);
}

// The background of `out`, with `pad` layers of background around it: the grid's border is then
// no surface of the background, and a voxel within pad/2 of the grid has no DT capped below
// pad/2 steps by the padded grid's own border.
Mask padded_background(const Mask& out, int pad) {
  Geometry pg = out.geometry();
  for (int a = 0; a < 3; ++a) pg.dims[std::size_t(a)] += 2 * pad;
  Mask bg(pg, std::uint8_t(1));
  for (int k = 0; k < out.nz(); ++k)
    for (int j = 0; j < out.ny(); ++j)
      for (int i = 0; i < out.nx(); ++i) bg(i + pad, j + pad, k + pad) = !out(i, j, k);
  return bg;
}

// How far beyond the grid the background matters for a floor (voxels): balls that reach a
// grid voxel with radius above the floor have centres within floor + one step of it.
int fill_reach(const Metric& metric, const Geometry& g, double floor) {
  if (metric.kind == MetricKind::chamfer) {
    const int face = std::min({metric.weights(1, 0, 0), metric.weights(0, 1, 0), metric.weights(0, 0, 1)});
    return (int(std::floor(floor)) + metric.weights.max_weight()) / face + 1;
  }
  const auto& s = g.spacing;
  return int(std::ceil((floor + std::hypot(s[0], s[1], s[2])) / std::min({s[0], s[1], s[2]}))) + 1;
}

// Fill on a chamfer metric, without regrowing the background's balls (which on a large grid are
// millions of big ones): a background voxel q stays background iff some ball B(c) of radius
// DT(c) > floor holds it. If q is in B(c), the voxel c' one mask step from c along a cheapest
// path to q has DT(c') >= DT(c) - w and cost(q - c') = cost(q - c) - w, so q is in B(c') too;
// walking on, q is in the ball of a voxel c' with floor <= cost(q - c') < floor + max weight,
// whose DT exceeds that cost and so the floor. Only voxels with DT(q) <= floor can be uncovered
// (the others hold their own ball), and each is tested against that small neighbourhood.
void fill_chamfer(Mask& out, const Metric& metric, double floor, Progress& progress) {
  const int reach_cost = int(std::floor(floor)) + metric.weights.max_weight();
  const int ext = fill_reach(metric, out.geometry(), floor);
  const int off = 2 * ext + 1;
  const Mask bg = padded_background(out, off);
  const ChamferField f = chamfer_field(bg, metric.weights, {}, progress);
  const ChamferDistanceTable table(metric.weights, {ext, ext, ext});
  std::vector<std::array<int, 4>> near;  // offsets (dx, dy, dz, cost) with cost < reach_cost
  for (int dz = -ext; dz <= ext; ++dz)
    for (int dy = -ext; dy <= ext; ++dy)
      for (int dx = -ext; dx <= ext; ++dx)
        if (const int c = table(dx, dy, dz); c < reach_cost) near.push_back({dx, dy, dz, c});
  tbb::parallel_for(0, out.nz(), [&](int k) {
    for (int j = 0; j < out.ny(); ++j)
      for (int i = 0; i < out.nx(); ++i) {
        if (out(i, j, k)) continue;
        const int I = i + off, J = j + off, K = k + off;
        if (double(f.at(I, J, K)) > floor) continue;  // holds its own ball
        bool covered = false;
        for (const auto& n : near) {
          const double dt = f.at(I + n[0], J + n[1], K + n[2]);
          if (dt > floor && double(n[3]) < dt) {
            covered = true;
            break;
          }
        }
        if (!covered) out(i, j, k) = 1;
      }
  });
}

}  // namespace

SmoothResult smooth(const Mask& mask, const SmoothOptions& opt, Progress& progress) {
  opt.validate();
  mask.geometry().validate();
  SmoothResult r;
  r.voxels_before = count_nonzero(mask);
  if (r.voxels_before == 0) throw InvalidData("the object is empty: nothing to smooth");
  const Metric metric = Metric::for_grid(opt.skeleton.metric, mask.geometry());
  // Default TP: half the skeleton's default (1 chamfer unit, or 1/3 of the smallest spacing in
  // mm): at the skeleton's TP 2 regrowth loses whole layers of a smooth object (39% of the
  // built-in ellipsoid), at TP 1 a few surface voxels (2%).
  SkeletonOptions so = opt.skeleton;
  so.lossless = false;
  if (!so.thinness) so.thinness = metric.default_thinness() / 2;
  const ResolvedSkeleton rs = so.resolve(metric);  // the one check; every round reuses it
  r.thinness = rs.thinness;
  // Default floor: the DT of a surface voxel under a one-voxel bump, which the bump moves from a
  // face step to an edge step (4 chamfer units, or sqrt(s_a^2 + s_b^2) mm); that voxel's ball
  // then reaches the bump, so balls up to that radius are dropped.
  const auto& sp = mask.geometry().spacing;
  const double one_voxel =
      metric.kind == MetricKind::euclidean
          ? std::min({std::hypot(sp[0], sp[1]), std::hypot(sp[0], sp[2]), std::hypot(sp[1], sp[2])})
          : double(std::min({metric.weights(1, 1, 0), metric.weights(1, 0, 1), metric.weights(0, 1, 1)}));
  r.min_radius = opt.min_radius.value_or(one_voxel);
  r.components_before = count_components(mask);
  progress.update("smooth", 0.0);
  Mask out = regrow_thinner(mask, rs, r.min_radius, progress);
  progress.check();
  if (opt.fill && metric.kind == MetricKind::chamfer && !opt.fill_by_regrowth) {
    fill_chamfer(out, metric, r.min_radius, progress);
  } else if (opt.fill) {
    // The background, padded so that the grid's border is not a surface of it.
    const int pad = 2 * fill_reach(metric, out.geometry(), r.min_radius) + 1;
    const Mask bg = padded_background(out, pad);
    ResolvedSkeleton fill = rs;  // the padded background has the mask's spacing, so its metric
    fill.lossless = true;  // exact but for the thin parts: fills dents, never adds surface noise
    const Mask bg_smooth = regrow_thinner(bg, fill, r.min_radius, progress);
    for (int k = 0; k < out.nz(); ++k)
      for (int j = 0; j < out.ny(); ++j)
        for (int i = 0; i < out.nx(); ++i) out(i, j, k) = !bg_smooth(i + pad, j + pad, k + pad);
  }
  progress.update("smooth", 1.0);
  r.voxels_after = count_nonzero(out);
  for (std::size_t i = 0; i < out.size(); ++i) {
    r.added += out.data()[i] && !mask.data()[i];
    r.removed += !out.data()[i] && mask.data()[i];
  }
  r.components_after = count_components(out);
  r.mask = std::move(out);
  return r;
}

}  // namespace voxrig
