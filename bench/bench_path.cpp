#include <benchmark/benchmark.h>

#include "volumes.hpp"
#include "voxrig/path/centerline.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/render/flythrough.hpp"

using namespace voxrig;

namespace {

// The trachea's tree at TP 1.5 (at 2.0 the main tube, whose axis falls between voxel centres,
// has no skeletal voxels), and its path from the top of the trachea into the left bronchus.
const SkeletonTree& trachea_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(bench::trachea(), {.thinness = 1.5}));
  return t;
}
std::array<int, 2> trachea_ends() {
  const SkeletonTree& t = trachea_tree();
  const BallSet balls(t);
  return {node_at(t, balls, Vec3(255, 255, 170)), node_at(t, balls, Vec3(90, 239, 12))};
}

}  // namespace

// `voxrig path` on the trachea without the file I/O: ball index, tree path, smoothing,
// clearance, resampling every 0.5 mm, frames (VMTK / Slicer: 5-20 s a centreline).
static void BM_Trachea_Path(benchmark::State& st) {
  const SkeletonTree& t = trachea_tree();
  const auto e = trachea_ends();
  std::size_t samples = 0;
  for (auto _ : st) samples = path_between(t, e[0], e[1]).samples.size();
  st.counters["samples"] = double(samples);
  st.counters["nodes"] = double(t.nodes.size());
}
BENCHMARK(BM_Trachea_Path)->Unit(benchmark::kMillisecond)->UseRealTime();

// `voxrig centerlines` on the insect: every branch of the pruned tree, sampled every 0.5 mm.
static void BM_Insect_Centerlines(benchmark::State& st) {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(bench::insect().mask, {.thinness = 2.0}));
  std::size_t branches = 0;
  for (auto _ : st) branches = centerline_network(t).branches.size();
  st.counters["branches"] = double(branches);
}
BENCHMARK(BM_Insect_Centerlines)->Unit(benchmark::kMillisecond)->UseRealTime();

// One fly-through frame at 512x512 from inside the trachea (frame 120 of the 0.5 mm path).
static void BM_Trachea_FlyThroughFrame512(benchmark::State& st) {
  const SkeletonTree& t = trachea_tree();
  const auto e = trachea_ends();
  static const Centerline line = path_between(t, e[0], e[1]);
  static const EndoscopyRenderer r(t, line, FlyThroughOptions{});
  std::size_t i = 0;
  for (auto _ : st) benchmark::DoNotOptimize(r.frame((i++ * 37) % line.samples.size()));
  st.counters["fps"] = benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Trachea_FlyThroughFrame512)->Unit(benchmark::kMillisecond)->UseRealTime();
