#include <benchmark/benchmark.h>

#include "volumes.hpp"
#include "voxrig/codec/vxs.hpp"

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
