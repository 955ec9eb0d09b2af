// The JSON files voxrig reads: FUZZ_KIND 0 a tree, 1 a pose (applied to a small tree), 2 an
// animation (baked on it).
#include "fuzz_common.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/tree_io.hpp"

#ifndef FUZZ_KIND
#error "define FUZZ_KIND"
#endif

namespace {
const voxrig::SkeletonTree& small_tree() {
  static const voxrig::SkeletonTree t = voxrig::build_skeleton_tree(voxrig::extract_skeleton(voxrig::generate_ellipsoid(), {}));
  return t;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto p = voxrig::fuzz::write_input(data, size, "input.json");
  return voxrig::fuzz::guarded([&] {
    if (FUZZ_KIND == 0) {
      const voxrig::SkeletonTree t = voxrig::read_tree(p);
      if (t.grid.voxel_count() <= (std::size_t(1) << 22) && t.nodes.size() < 20000) (void)voxrig::reconstruct(t);
    } else if (FUZZ_KIND == 1) {
      const voxrig::Pose pose = voxrig::read_pose(p);
      (void)voxrig::apply_pose(small_tree(), pose);
    } else {
      const voxrig::Animation a = voxrig::read_animation(p);
      const voxrig::Rig rig = voxrig::make_rig(small_tree(), a);
      (void)voxrig::bake(a, rig);
    }
  });
}
