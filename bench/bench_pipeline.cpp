#include <benchmark/benchmark.h>

#include "volumes.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;

// The trachea (512x512x181) through the whole pipeline in memory: DT, skeleton at TP 2.0, tree,
// regrowth on the full grid.
static void BM_Trachea_Pipeline(benchmark::State& st) {
  const Mask& m = bench::trachea();
  std::size_t nodes = 0;
  for (auto _ : st) {
    const Skeleton s = extract_skeleton(m, {.thinness = 2.0});
    const SkeletonTree t = build_skeleton_tree(s);
    benchmark::DoNotOptimize(reconstruct(t));
    nodes = t.nodes.size();
  }
  st.counters["nodes"] = double(nodes);
}
BENCHMARK(BM_Trachea_Pipeline)->Unit(benchmark::kMillisecond)->UseRealTime();

// Insect end to end (no file I/O): DT, skeleton, tree, one regrown frame.
static void BM_Insect_Pipeline(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  for (auto _ : st) {
    const SkeletonTree t = build_skeleton_tree(extract_skeleton(m, {.thinness = 2.0}));
    benchmark::DoNotOptimize(reconstruct(t));
  }
}
BENCHMARK(BM_Insect_Pipeline)->Unit(benchmark::kMillisecond)->UseRealTime();

// 512^3: the insect scaled 4x (8.7 million object voxels): DT, skeleton (TP 2.0), tree, one
// regrown frame on the full grid.
static void BM_Insect512_Pipeline(benchmark::State& st) {
  static const Mask big = bench::scaled_insect(4);
  std::size_t nodes = 0;
  for (auto _ : st) {
    const SkeletonTree t = build_skeleton_tree(extract_skeleton(big, {.thinness = 2.0}));
    benchmark::DoNotOptimize(reconstruct(t));
    nodes = t.nodes.size();
  }
  st.counters["nodes"] = double(nodes);
}
BENCHMARK(BM_Insect512_Pipeline)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
