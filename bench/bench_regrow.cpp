#include <benchmark/benchmark.h>

#include <numbers>

#include "volumes.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig;

namespace {
const SkeletonTree& insect_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(bench::insect().mask, {.thinness = 2.0}));
  return t;
}
}  // namespace

// One frame: regrow the insect from its TP 2.0 skeleton (the paper: 3.68 s a frame).
static void BM_Insect_Regrow_Rest(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(reconstruct(insect_tree()));
}
BENCHMARK(BM_Insect_Regrow_Rest)->Unit(benchmark::kMillisecond)->UseRealTime();

// A posed frame: rotate the front-left leg (real centres) and regrow.
static void BM_Insect_PoseAndRegrow(benchmark::State& st) {
  const auto& leg = bench::insect().legs.front();
  const LimbChoice c = find_limb(insect_tree(), leg.hip, leg.foot);
  for (auto _ : st) {
    SkeletonTree t = insect_tree();
    rotate_limb(t, c.joint, c.child, Eigen::AngleAxisd(-std::numbers::pi / 3, Vec3::UnitX()).toRotationMatrix());
    benchmark::DoNotOptimize(reconstruct(t));
  }
}
BENCHMARK(BM_Insect_PoseAndRegrow)->Unit(benchmark::kMillisecond)->UseRealTime();
