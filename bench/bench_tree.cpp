#include <benchmark/benchmark.h>

#include "volumes.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;

// The insect's skeleton tree at TP 2.0, alpha 0.9 (the paper: 48.4 s for the complete graph).
static void BM_Insect_Tree(benchmark::State& st) {
  static const Skeleton s = extract_skeleton(bench::insect().mask, {.thinness = 2.0});
  for (auto _ : st) benchmark::DoNotOptimize(build_skeleton_tree(s, {.alpha = 0.9}));
  st.counters["nodes"] = double(s.voxels.size());
}
BENCHMARK(BM_Insect_Tree)->Unit(benchmark::kMillisecond)->UseRealTime();

// The reference O(n^2) Prim on the same nodes, for the ratio.
static void BM_Insect_Tree_PrimReference(benchmark::State& st) {
  static const MstPoints p = mst_points(extract_skeleton(bench::insect().mask, {.thinness = 2.0}));
  for (auto _ : st) benchmark::DoNotOptimize(prim_complete_graph(p, 0.9));
}
BENCHMARK(BM_Insect_Tree_PrimReference)->Unit(benchmark::kMillisecond)->UseRealTime();

// Exact MST of 100,000 skeletal nodes.
static void BM_Mst_100k(benchmark::State& st) {
  const MstPoints& p = bench::points100k();
  for (auto _ : st) benchmark::DoNotOptimize(minimum_spanning_forest(p, 0.9));
  st.counters["nodes"] = double(p.position.size());
}
BENCHMARK(BM_Mst_100k)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
