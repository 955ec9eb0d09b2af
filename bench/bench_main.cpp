// Google Benchmark entry point. Run: build/voxrig_bench [--benchmark_filter=REGEX]
// Timings are wall-clock medians over repetitions (--benchmark_repetitions=N); this machine has
// 2 shared cores, so compare ratios measured in one run rather than absolute numbers across runs.
#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
