#pragma once
// Fixed, generated inputs of the benchmarks (built once per process).
#include <random>

#include "voxrig/core/grid.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::bench {

/// A solid ball filling a 256^3 grid (radius 127.5): the DT speed reference.
inline const Mask& ball256() {
  static const Mask m = [] {
    Geometry g;
    g.dims = {256, 256, 256};
    Mask b(g);
    const double c = 127.5, r2 = 127.5 * 127.5;
    for (int k = 0; k < 256; ++k)
      for (int j = 0; j < 256; ++j)
        for (int i = 0; i < 256; ++i)
          b(i, j, k) = (i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r2;
    return b;
  }();
  return m;
}

// A ball of radius 230 in 512^3 (isotropic; callers set their own spacing on a copy).
inline const Mask& ball512() {
  static const Mask m = [] {
    Geometry g;
    g.dims = {512, 512, 512};
    Mask b(g, Mask::Uninitialized{});
    std::uint8_t* d = b.data();
    for (int k = 0; k < 512; ++k)
      for (int j = 0; j < 512; ++j)
        for (int i = 0; i < 512; ++i, ++d)
          *d = (i - 255.5) * (i - 255.5) + (j - 255.5) * (j - 255.5) + (k - 255.5) * (k - 255.5) <= 230.0 * 230.0;
    return b;
  }();
  return m;
}

inline const Insect& insect() {
  static const Insect in = generate_insect();
  return in;
}

inline const Mask& trachea() {
  static const Mask m = generate_trachea();
  return m;
}

/// The insect scaled up by an integer factor (nearest neighbour): 128 f voxels a side.
inline Mask scaled_insect(int f) {
  const int n = 128 * f;
  Geometry g;
  g.dims = {n, n, n};
  Mask big(g);
  const Mask& small = insect().mask;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j) {
      std::uint8_t* row = &big(0, j, k);
      const std::uint8_t* src = &small(0, j / f, k / f);
      for (int i = 0; i < n; ++i) row[i] = src[i / f];
    }
  return big;
}

/// 100,000 skeletal nodes: the thick (TP 0.5) skeleton of a 3x-scaled insect, cut to 100k in
/// raster order - dense medial surfaces and long gaps, like real skeletons.
inline const MstPoints& points100k() {
  static const MstPoints p = [] {
    Skeleton s = extract_skeleton(scaled_insect(3), {.thinness = 0.5});
    if (s.voxels.size() > 100000) s.voxels.resize(100000);
    return mst_points(s);
  }();
  return p;
}

}  // namespace voxrig::bench

namespace voxrig::bench {

/// Peak resident memory since the last reset_peak_memory(), in MiB (Linux VmHWM).
double peak_memory_mib();
/// Resets the kernel's peak-RSS counter for this process (writes 5 to /proc/self/clear_refs).
void reset_peak_memory();

/// The skull stand-in: a 256x256x108 head of 0.957x0.957x1.5 mm voxels with a 2-5 voxel thick
/// shell and a jaw, like the bone of Debian's head CT above 226 HU (used when the real scan is
/// not there).
const Mask& skull_like();

}  // namespace voxrig::bench
