#include <benchmark/benchmark.h>

#include <filesystem>

#include "volumes.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"

using namespace voxrig;

namespace {
const Grid<float>& phantom256() {
  static const Grid<float> p = generate_phantom(256);
  return p;
}
}  // namespace

// 512x512 shaded insect on both cores (target < 200 ms), renderer prepared once.
static void BM_Render_Insect_Shaded_512(benchmark::State& st) {
  const VolumeRenderer r{AnyGrid(bench::insect().mask), RenderMode::shaded};
  RenderOptions o;
  for (auto _ : st) benchmark::DoNotOptimize(r.render(o));
}
BENCHMARK(BM_Render_Insect_Shaded_512)->Unit(benchmark::kMillisecond)->UseRealTime();

// The same including the one-time preparation (float copy, smoothing, blocks).
static void BM_Render_Insect_Shaded_512_WithSetup(benchmark::State& st) {
  RenderOptions o;
  for (auto _ : st) benchmark::DoNotOptimize(render(AnyGrid(bench::insect().mask), o));
}
BENCHMARK(BM_Render_Insect_Shaded_512_WithSetup)->Unit(benchmark::kMillisecond)->UseRealTime();

// 512x512 DVR of a 256^3 grey volume (target < 1 s).
static void BM_Render_Phantom256_Dvr_512(benchmark::State& st) {
  const VolumeRenderer r{AnyGrid(phantom256()), RenderMode::dvr};
  RenderOptions o;
  o.mode = RenderMode::dvr;
  for (auto _ : st) benchmark::DoNotOptimize(r.render(o));
}
BENCHMARK(BM_Render_Phantom256_Dvr_512)->Unit(benchmark::kMillisecond)->UseRealTime();

static void BM_Render_Phantom256_Mip_512(benchmark::State& st) {
  const VolumeRenderer r{AnyGrid(phantom256()), RenderMode::mip};
  RenderOptions o;
  o.mode = RenderMode::mip;
  for (auto _ : st) benchmark::DoNotOptimize(r.render(o));
}
BENCHMARK(BM_Render_Phantom256_Mip_512)->Unit(benchmark::kMillisecond)->UseRealTime();

// A 72-frame 512x512 turntable of the insect encoded to H.264 by ffmpeg (target < 15 s).
static void BM_Turntable72_Insect_Mp4(benchmark::State& st) {
  const VolumeRenderer r{AnyGrid(bench::insect().mask), RenderMode::shaded};
  const auto path = std::filesystem::temp_directory_path() / "voxrig-bench-spin.mp4";
  for (auto _ : st)
    encode_video(path, 72, 24, [&](int i) {
      RenderOptions o;
      o.azimuth = 5.0 * i;
      return r.render(o);
    });
  std::filesystem::remove(path);
}
BENCHMARK(BM_Turntable72_Insect_Mp4)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
