#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "volumes.hpp"
#include "voxrig/dt/chamfer345.hpp"

using namespace voxrig;

// <3,4,5> DT of the 256^3 ball on one core; items/s = voxels/s.
static void BM_Chamfer345_TwoPass_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(chamfer345(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Chamfer345_TwoPass_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

// The field alone (what the skeleton step uses): no copy to the full grid.
static void BM_Chamfer345_Field_Ball256(benchmark::State& st) {
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(chamfer345_field(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Chamfer345_Field_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Chamfer345_Peel_Ball256(benchmark::State& st) {
  const Mask& m = bench::ball256();
  for (auto _ : st) benchmark::DoNotOptimize(chamfer345(m, {.method = DistanceMethod::peel}));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Chamfer345_Peel_Ball256)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

static void BM_Chamfer345_Insect(benchmark::State& st) {
  const Mask& m = bench::insect().mask;
  for (auto _ : st) benchmark::DoNotOptimize(chamfer345_field(m));
  st.SetItemsProcessed(st.iterations() * int64_t(m.size()));
}
BENCHMARK(BM_Chamfer345_Insect)->Unit(benchmark::kMillisecond)->UseRealTime();
