#include <benchmark/benchmark.h>

#include "volumes.hpp"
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
