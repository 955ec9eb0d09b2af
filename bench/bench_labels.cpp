// Label maps: every label's skeleton tree at once (pipeline/labels.hpp) against one skeleton of
// the union mask, on a dense generated label map of 512^3 voxels and 2,000 labels (compact cells,
// generate_labels) and a 256^3 one of 400. The goal: all labels within 3x the union's time.
// kimimaro's published figure for a 512^3 connectomics cutout of 2,124 labels is about 6.5 minutes
// at 4.1 GB peak (its labels are neurites, not compact cells; the data differ, the scale not).
#include <benchmark/benchmark.h>

#include <map>
#include <utility>

#include "voxrig/generate/shapes.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/pipeline/skeletonize.hpp"

using namespace voxrig;

namespace {

const AnyGrid& labels(int n, int cells) {
  static std::map<std::pair<int, int>, AnyGrid> made;
  auto it = made.find({n, cells});
  if (it == made.end()) it = made.emplace(std::make_pair(n, cells), AnyGrid(generate_labels(n, cells, 1))).first;
  return it->second;
}

void all_labels(benchmark::State& st, int n, int cells) {
  const AnyGrid& v = labels(n, cells);
  std::size_t nodes = 0;
  for (auto _ : st) {
    nodes = 0;
    label_trees(v, LabelMapOptions{}, [&](LabelTree&& t) { nodes += t.nodes; });
  }
  st.counters["labels"] = cells;
  st.counters["nodes"] = double(nodes);
  st.counters["Mvoxel/s"] = benchmark::Counter(double(n) * n * n * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
}

// The same grid's union mask (every voxel but background) read, segmented and skeletonised once.
void union_mask(benchmark::State& st, int n, int cells) {
  const AnyGrid& v = labels(n, cells);
  for (auto _ : st) {
    const Skeleton s = skeleton_from_grid(v, SegmentRule::positive(), {});
    benchmark::DoNotOptimize(build_skeleton_tree(s).nodes.data());
  }
}

void BM_Labels256_400_All(benchmark::State& st) { all_labels(st, 256, 400); }
void BM_Labels256_400_Union(benchmark::State& st) { union_mask(st, 256, 400); }
void BM_Labels512_2000_All(benchmark::State& st) { all_labels(st, 512, 2000); }
void BM_Labels512_2000_Union(benchmark::State& st) { union_mask(st, 512, 2000); }

}  // namespace

BENCHMARK(BM_Labels256_400_All)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_Labels256_400_Union)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_Labels512_2000_All)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_Labels512_2000_Union)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
