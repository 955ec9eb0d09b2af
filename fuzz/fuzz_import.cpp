// Animation import: FUZZ_EXT ".bvh" or ".glb"/".gltf", against the tree of a small volume whose
// armature the seeds were exported from.
#include "fuzz_common.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/skeleton/thinness.hpp"

#ifndef FUZZ_EXT
#error "define FUZZ_EXT"
#endif

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const voxrig::SkeletonTree t = voxrig::build_skeleton_tree(voxrig::extract_skeleton(voxrig::generate_ellipsoid(), {}));
  const std::string ext = FUZZ_EXT;
  const auto p = voxrig::fuzz::write_input(data, size, "input" + ext);
  return voxrig::fuzz::guarded([&] {
    if (ext == ".bvh") (void)voxrig::read_bvh(p, t);
    else (void)voxrig::read_gltf(p, t);
  });
}
