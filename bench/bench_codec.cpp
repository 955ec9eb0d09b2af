#include <benchmark/benchmark.h>

#include "volumes.hpp"
#include "voxrig/codec/vxs.hpp"
#include "voxrig/model/model.hpp"
#include "voxrig/morph/morph.hpp"
#include "voxrig/filter/smooth.hpp"
#include "voxrig/physics/simulate.hpp"

using namespace voxrig;

// `voxrig compress --lossless` on the trachea without the file I/O: the lossless skeleton (DT,
// centres of maximal balls) coded as one candidate, the mask rows as the other, LZMA2, CRC.
static void BM_Trachea_Compress_Lossless(benchmark::State& st) {
  const Mask& m = bench::trachea();
  std::size_t bytes = 0;
  for (auto _ : st) bytes = compress(m, {.lossless = true}).bytes.size();
  st.counters["bytes"] = double(bytes);
}
BENCHMARK(BM_Trachea_Compress_Lossless)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig decompress` of it: LZMA2, row decoding into the 512x512x181 grid.
static void BM_Trachea_Decompress_Lossless(benchmark::State& st) {
  static const Compressed z = compress(bench::trachea(), {.lossless = true});
  for (auto _ : st) benchmark::DoNotOptimize(decompress(z.bytes));
  st.counters["bytes"] = double(z.bytes.size());
}
BENCHMARK(BM_Trachea_Decompress_Lossless)->Unit(benchmark::kMillisecond)->UseRealTime();

// Lossy (the skeleton at TP 2) and its decompression: regrowth from the balls.
static void BM_Insect_Compress_Lossy(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  std::size_t bytes = 0;
  for (auto _ : st) bytes = compress(m).bytes.size();
  st.counters["bytes"] = double(bytes);
}
BENCHMARK(BM_Insect_Compress_Lossy)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Insect_Decompress_Lossy(benchmark::State& st) {
  static const Compressed z = compress(bench::insect().mask);
  for (auto _ : st) benchmark::DoNotOptimize(decompress(z.bytes));
}
BENCHMARK(BM_Insect_Decompress_Lossy)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig smooth` on the insect: the TP-1 skeleton regrown with the radius floor, then the fill
// of the background's dents by the local test.
static void BM_Insect_Smooth(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  std::size_t removed = 0;
  for (auto _ : st) removed = smooth(m).removed;
  st.counters["removed"] = double(removed);
}
BENCHMARK(BM_Insect_Smooth)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig model` of the figure in docs/modelling-and-smoothing.md: 12 nodes, 11 round cones.
static void BM_Model_Figure(benchmark::State& st) {
  ModelSkeleton f;
  f.grid.dims = {96, 64, 96};
  const std::vector<std::pair<Vec3, double>> n = {
      {{48, 32, 38}, 8}, {{48, 32, 58}, 9}, {{48, 32, 70}, 4}, {{48, 32, 80}, 8}, {{30, 32, 56}, 3.5}, {{16, 32, 46}, 3},
      {{66, 32, 56}, 3.5}, {{80, 32, 46}, 3}, {{40, 32, 20}, 4.5}, {{38, 36, 4}, 3.5}, {{56, 32, 20}, 4.5}, {{58, 36, 4}, 3.5}};
  for (std::size_t i = 0; i < n.size(); ++i) f.nodes.push_back({std::to_string(i), n[i].first, n[i].second});
  f.edges = {{0, 1}, {1, 2}, {2, 3}, {1, 4}, {4, 5}, {1, 6}, {6, 7}, {0, 8}, {8, 9}, {0, 10}, {10, 11}};
  for (auto _ : st) benchmark::DoNotOptimize(model_volume(f));
}
BENCHMARK(BM_Model_Figure)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig morph` without the file I/O: 24 frames from the insect to its copy shifted by 6
// voxels, lossless skeletons (6,014 nodes a side), pairing included.
static void BM_Insect_Morph24(benchmark::State& st) {
  const Mask& a = bench::insect().mask;
  static const Mask b = [&] {
    Mask m(a.geometry());
    for (int k = 0; k < a.nz(); ++k)
      for (int j = 0; j < a.ny(); ++j)
        for (int i = 0; i + 6 < a.nx(); ++i) m(i + 6, j, k) = a(i, j, k);
    return m;
  }();
  const SkeletonOptions so{.lossless = true};
  std::size_t pairs = 0;
  for (auto _ : st) {
    const MorphPairing p = pair_nodes(build_skeleton_tree(extract_skeleton(a, so)), build_skeleton_tree(extract_skeleton(b, so)), a, b);
    for (int f = 0; f < 24; ++f) benchmark::DoNotOptimize(morph_frame(p, f / 23.0));
    pairs = p.pairs.size();
  }
  st.counters["pairs"] = double(pairs);
}
BENCHMARK(BM_Insect_Morph24)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig simulate` on the insect's tree: 100 frames at 24 fps, gravity, the default springs.
static void BM_Insect_Simulate100(benchmark::State& st) {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(bench::insect().mask));
  SimulateOptions o;
  o.frames = 100;
  int substeps = 0;
  for (auto _ : st) substeps = simulate(t, o).substeps;
  st.counters["substeps"] = double(substeps);
}
BENCHMARK(BM_Insect_Simulate100)->Unit(benchmark::kMillisecond)->UseRealTime();
