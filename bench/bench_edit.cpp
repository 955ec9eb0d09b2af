// The editor's interactive steps on the insect, the trachea and the skull CT: opening a session,
// a thinness change (skeleton, tree, regrowth quality, the tree sent to the page), a limb rotation
// (pose, regrowth) and the surface the page draws.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "voxrig/edit/mesh.hpp"
#include "voxrig/edit/session.hpp"
#include "voxrig/io/volume_io.hpp"
#include "volumes.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

// A volume as the editor gets it: a file.
SourceRequest source(const char* name) {
  const fs::path dir = fs::temp_directory_path() / "voxrig-bench-edit";
  fs::create_directories(dir);
  const std::string n = name;
  if (n == "skull") {
    const fs::path ct = fs::path(VOXRIG_SOURCE_DIR) / "tests/data/debian/cranium/matrix.dat";
    if (fs::exists(ct))
      return {.path = ct.string(), .dims = {256, 256, 108}, .type = "int16", .spacing = {0.9570312, 0.9570312, 1.5},
              .threshold = 226};
    const fs::path p = dir / "skull_like.nrrd";
    if (!fs::exists(p)) write_volume(p, AnyGrid(bench::skull_like()));
    return {.path = p.string()};
  }
  const fs::path p = dir / (n + ".nrrd");
  if (!fs::exists(p)) write_volume(p, AnyGrid(n == "insect" ? bench::insect().mask : bench::trachea()));
  return {.path = p.string()};
}

EditOptions options() {
  EditOptions o;
  o.out_dir = fs::temp_directory_path();
  return o;
}

void open_session(benchmark::State& st, const char* name) {
  const SourceRequest src = source(name);
  for (auto _ : st) {
    EditSession s(source_for(src), options());
    benchmark::DoNotOptimize(s.state());
  }
}

// A slider step: the skeleton at another thinness and the tree the page draws.
void thinness_step(benchmark::State& st, const char* name) {
  EditSession s(source_for(source(name)), options());
  bool flip = false;
  for (auto _ : st) {
    s.set_skeleton({{"thinness", flip ? 2.0 : 2.6}, {"merge", "bench"}});
    benchmark::DoNotOptimize(s.tree("posed").dump());
    flip = !flip;
  }
}

// The rig's significance slider: the rig again (bridges, pruning, joints), its regrowth and
// quality, and the tree sent to the page.
void significance_step(benchmark::State& st, const char* name) {
  EditOptions o = options();
  o.rig = true;
  EditSession s(source_for(source(name)), o);
  bool flip = false;
  for (auto _ : st) {
    s.set_skeleton({{"significance", flip ? 1.0 : 1.5}, {"merge", "bench"}});
    benchmark::DoNotOptimize(s.tree("posed").dump());
    flip = !flip;
  }
}

// A limb release: the rotation, the regrown object and its surface.
void rotate_step(benchmark::State& st, const char* name) {
  EditSession s(source_for(source(name)), options());
  const nlohmann::json tree = s.tree("rest");
  // A limb a third of the way down the tree: a node and its first child.
  const auto& parent = tree["parent"];
  int child = int(parent.size()) / 3;
  while (child > 0 && parent[std::size_t(child)].get<int>() < 0) --child;
  const int joint = parent[std::size_t(child)].get<int>();
  double angle = 20;
  for (auto _ : st) {
    s.edit({{"op", "rotate"}, {"joint", joint}, {"child", child}, {"axis", {1, 0, 0}}, {"angle", angle}, {"merge", "bench"}});
    benchmark::DoNotOptimize(s.mesh("posed"));
    angle = -angle;
  }
}

void surface(benchmark::State& st, const char* name) {
  const SourceRequest src = source(name);
  const Mask m = mask_from_source(source_for(src));
  std::size_t bytes = 0;
  for (auto _ : st) {
    const std::string b = encode_mesh(mask_surface(m, {.smoothing = int(st.range(0)), .adaptivity = st.range(1) / 10.0}));
    bytes = b.size();
    benchmark::DoNotOptimize(b);
  }
  st.counters["bytes"] = double(bytes);
}

}  // namespace

BENCHMARK_CAPTURE(open_session, insect, "insect")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(thinness_step, insect, "insect")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(rotate_step, insect, "insect")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(significance_step, insect, "insect")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(surface, insect, "insect")->Args({0, 0})->Args({8, 0})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(open_session, trachea, "trachea")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(thinness_step, trachea, "trachea")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_CAPTURE(rotate_step, trachea, "trachea")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_CAPTURE(open_session, skull, "skull")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK_CAPTURE(thinness_step, skull, "skull")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_CAPTURE(rotate_step, skull, "skull")->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(5);
BENCHMARK_CAPTURE(surface, skull, "skull")->Args({8, 0})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
