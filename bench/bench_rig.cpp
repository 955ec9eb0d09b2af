// The rig: building it from a tree with its object (bridges, pruning, joints, names, limits) on
// the insect, the figure, a lossless tree of about 200k nodes (the skull CT's, or a scaled insect's
// without the scans), and a significance change as the editor's slider makes it.
#include <benchmark/benchmark.h>

#include <filesystem>

#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/rig/rig.hpp"
#include "volumes.hpp"

using namespace voxrig;
namespace fs = std::filesystem;

namespace {

struct Case {
  ObjectField field;
  SkeletonTree tree;
};

Case make_case(const Mask& m, bool lossless) {
  SkeletonOptions so;
  so.lossless = lossless;
  const ResolvedSkeleton rs = so.resolve(m.geometry());
  Case c{field_from_mask(m, rs), {}};
  c.tree = build_skeleton_tree(skeleton_from_field(c.field, rs));
  return c;
}

const Case& lossless_skull() {
  static const Case c = [] {
    const fs::path ct = fs::path(VOXRIG_SOURCE_DIR) / "tests/data/debian/cranium/matrix.dat";
    if (fs::exists(ct)) {
      const VolumeSource src = source_for({.path = ct.string(), .dims = {256, 256, 108}, .type = "int16",
                                           .spacing = {0.9570312, 0.9570312, 1.5}, .threshold = 226});
      return make_case(mask_from_source(src), true);
    }
    return make_case(bench::scaled_insect(2), true);
  }();
  return c;
}

void rig(benchmark::State& st, const Case& c, RigOptions ro = {}) {
  const RestObject obj = rest_object(c.field);
  std::size_t joints = 0;
  for (auto _ : st) {
    const SkeletonTree r = build_rig(c.tree, ro, &obj);
    joints = r.rig->joints.size();
    benchmark::DoNotOptimize(r.nodes.data());
  }
  st.counters["nodes"] = double(c.tree.nodes.size());
  st.counters["joints"] = double(joints);
}

void BM_RigInsect(benchmark::State& st) {
  static const Case c = make_case(bench::insect().mask, false);
  rig(st, c);
}
void BM_RigFigure(benchmark::State& st) {
  static const Case c = make_case(generate_figure(1).mask, false);
  rig(st, c);
}
void BM_RigLossless200k(benchmark::State& st) { rig(st, lossless_skull()); }
// The editor's significance slider on the insect: one more rig at a new threshold.
void BM_RigInsectSignificanceStep(benchmark::State& st) {
  static const Case c = make_case(bench::insect().mask, false);
  rig(st, c, {.significance = 1.5});
}

}  // namespace

BENCHMARK(BM_RigInsect)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RigFigure)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RigInsectSignificanceStep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RigLossless200k)->Unit(benchmark::kMillisecond)->Iterations(3);
