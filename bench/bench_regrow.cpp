#include <benchmark/benchmark.h>

#include <numbers>

#include "volumes.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/regrow/reconstruct.hpp"

using namespace voxrig;

namespace {
const SkeletonTree& insect_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(bench::insect().mask, {.thinness = 2.0}));
  return t;
}
}  // namespace

// One frame: regrow the insect from its TP 2.0 skeleton (the paper: 3.68 s a frame).
static void BM_Insect_Regrow_Rest(benchmark::State& st) {
  for (auto _ : st) benchmark::DoNotOptimize(reconstruct(insect_tree()));
}
BENCHMARK(BM_Insect_Regrow_Rest)->Unit(benchmark::kMillisecond)->UseRealTime();

// A posed frame: rotate the front-left leg (real centres) and regrow.
static void BM_Insect_PoseAndRegrow(benchmark::State& st) {
  const auto& leg = bench::insect().legs.front();
  const LimbChoice c = find_limb(insect_tree(), leg.hip, leg.foot);
  for (auto _ : st) {
    SkeletonTree t = insect_tree();
    rotate_limb(t, c.joint, c.child, Eigen::AngleAxisd(-std::numbers::pi / 3, Vec3::UnitX()).toRotationMatrix());
    benchmark::DoNotOptimize(reconstruct(t));
  }
}
BENCHMARK(BM_Insect_PoseAndRegrow)->Unit(benchmark::kMillisecond)->UseRealTime();

// The 24-frame leg fold of the demo written as VDB frames (target < 2 s).
#include <filesystem>

#include "voxrig/pipeline/animate.hpp"

static void BM_Insect_Fold24_Vdb(benchmark::State& st) {
  const auto& leg = bench::insect().legs.front();
  const LimbChoice c = find_limb(insect_tree(), leg.hip, leg.foot);
  Animation a;
  a.fps = 24;
  Keyframe k0, k1;
  k1.time = 23.0 / 24.0;
  k1.pose.rotations.push_back({{c.joint, "bench"}, NodeRef{c.child, "bench"},
                               Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 3, Vec3::UnitX()))});
  a.keys = {k0, k1};
  const Rig rig = make_rig(insect_tree(), a);
  const Clip clip = bake(a, rig);
  const auto dir = std::filesystem::temp_directory_path() / "voxrig-bench-fold";
  for (auto _ : st) benchmark::DoNotOptimize(animate_to_files(rig, clip, dir, {}));
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_Insect_Fold24_Vdb)->Unit(benchmark::kMillisecond)->UseRealTime();

// Pose through the armature (FK) and regrow one frame.
static void BM_Insect_ArmaturePoseAndRegrow(benchmark::State& st) {
  const auto& leg = bench::insect().legs.front();
  const LimbChoice c = find_limb(insect_tree(), leg.hip, leg.foot);
  Pose p;
  p.rotations.push_back({{c.joint, "bench"}, NodeRef{c.child, "bench"},
                         Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 3, Vec3::UnitX()))});
  for (auto _ : st) benchmark::DoNotOptimize(reconstruct(apply_pose(insect_tree(), p)));
}
BENCHMARK(BM_Insect_ArmaturePoseAndRegrow)->Unit(benchmark::kMillisecond)->UseRealTime();

// Blended joints against rigid balls on a 90-degree capsule elbow (counters: the figures).
#include "elbow_study.hpp"

static void BM_Elbow90_RigidVsBlended(benchmark::State& st) {
  ElbowStudy s;
  for (auto _ : st) s = elbow_study(90.0);
  st.counters["rest_volume"] = double(s.rest.volume);
  st.counters["rigid_volume"] = double(s.rigid.volume);
  st.counters["blended_volume"] = double(s.blended.volume);
  st.counters["rest_faces"] = double(s.rest.faces);
  st.counters["rigid_faces"] = double(s.rigid.faces);
  st.counters["blended_faces"] = double(s.blended.faces);
  st.counters["rest_rough"] = s.rest.roughness;
  st.counters["rigid_rough"] = s.rigid.roughness;
  st.counters["blended_rough"] = s.blended.roughness;
}
BENCHMARK(BM_Elbow90_RigidVsBlended)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
