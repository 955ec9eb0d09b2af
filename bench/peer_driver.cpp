// voxrig's side of bench/compare_peers.py: one step on a raw volume, timed in-process the way the
// peers' drivers time theirs, so the two columns of a row come from the same kind of run.
//
//   voxrig_peer_driver edt IN.raw NX NY NZ WX WY WZ THREADS REPS [OUT.f32]
//       the exact Euclidean DT (uint8 in, float32 mm out), euclidean_distance()
//   voxrig_peer_driver threshold IN.raw NX NY NZ THREADS REPS
//       uint8 > 0 to a mask, segment()
//
// Each prints one JSON line: seconds_min, seconds_median (over REPS runs) and a check value.
// THREADS 0 means all cores.
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "voxrig/core/segment.hpp"
#include "voxrig/dt/euclidean.hpp"

using namespace voxrig;

namespace {

Mask read_raw(const char* path, int nx, int ny, int nz) {
  Geometry g;
  g.dims = {nx, ny, nz};
  Mask m(g, Mask::Uninitialized{});
  FILE* f = std::fopen(path, "rb");
  if (!f || std::fread(m.data(), 1, m.size(), f) != m.size()) {
    std::fprintf(stderr, "cannot read %zu bytes from %s\n", m.size(), path);
    std::exit(3);
  }
  std::fclose(f);
  return m;
}

template <class F>
void timed_runs(int reps, F&& run, double check) {
  std::vector<double> s;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    check = run();
    s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(s.begin(), s.end());
  std::printf("{\"seconds_min\": %.6f, \"seconds_median\": %.6f, \"check\": %.9g}\n", s.front(), s[s.size() / 2], check);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string step = argc > 1 ? argv[1] : "";
  if (!((step == "edt" && argc >= 11) || (step == "threshold" && argc >= 8))) {
    std::fprintf(stderr, "usage: voxrig_peer_driver edt IN.raw NX NY NZ WX WY WZ THREADS REPS [OUT.f32]\n"
                         "       voxrig_peer_driver threshold IN.raw NX NY NZ THREADS REPS\n");
    return 2;
  }
  Mask m = read_raw(argv[2], std::atoi(argv[3]), std::atoi(argv[4]), std::atoi(argv[5]));
  const int a = step == "edt" ? 9 : 6;
  const int threads = std::atoi(argv[a]), reps = std::max(1, std::atoi(argv[a + 1]));
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
  if (step == "threshold") {
    AnyGrid v(m);
    timed_runs(reps, [&] { return double(segment(v, SegmentRule{}).data()[0]); }, 0);
    return 0;
  }
  m.geometry().spacing = {std::atof(argv[6]), std::atof(argv[7]), std::atof(argv[8])};
  Grid<float> out;
  timed_runs(reps, [&] {
    out = Grid<float>();  // the previous result is freed first, as the peer's driver frees its own
    out = euclidean_distance(m);
    return double(*std::max_element(out.values().begin(), out.values().end()));
  }, 0);
  if (argc > 11) {
    FILE* o = std::fopen(argv[11], "wb");
    if (!o || std::fwrite(out.data(), 4, out.size(), o) != out.size()) return 3;
    std::fclose(o);
  }
  return 0;
}
