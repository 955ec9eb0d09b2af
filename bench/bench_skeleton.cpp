#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "volumes.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;

// DT + skeletal voxels of the insect at TP 2.0 (the paper: 7.75 s on an R10000).
static void BM_Insect_DistanceAndSkeleton(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  for (auto _ : st) benchmark::DoNotOptimize(extract_skeleton(m, {.thinness = 2.0}));
}
BENCHMARK(BM_Insect_DistanceAndSkeleton)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Insect_Lossless(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  for (auto _ : st) benchmark::DoNotOptimize(extract_skeleton(m, {.thinness = 2.0, .lossless = true}));
}
BENCHMARK(BM_Insect_Lossless)->Unit(benchmark::kMillisecond)->UseRealTime();

// The thinness test alone, one core, on the <3,4,5> field of a fat object at 512^3 (a ball of
// radius 230: 51 M object voxels); bytes/s = voxels of the grid a second.
static void BM_Thinness_Ball512_OneCore(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  static const ChamferField f = chamfer345_field(bench::ball512());
  for (auto _ : st) benchmark::DoNotOptimize(extract_skeleton(f, SkeletonOptions{.thinness = 2.0}));
  st.SetBytesProcessed(st.iterations() * int64_t(512) * 512 * 512);
}
BENCHMARK(BM_Thinness_Ball512_OneCore)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
