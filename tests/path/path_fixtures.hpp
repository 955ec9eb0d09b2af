#pragma once
// Shared by the centreline, network, path-file and camera tests.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "testing.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::fixtures {

namespace fs = std::filesystem;

/// A Y of tubes (a stem and two arms) on a 0.5 mm grid away from the origin, and its tree.
inline SkeletonTree y_tree() {
  Mask m(fixtures::dims(48, 48, 12), 0);
  auto seg = [&](Vec3 a, Vec3 b, double r) {
    for (int k = 0; k < 12; ++k)
      for (int j = 0; j < 48; ++j)
        for (int i = 0; i < 48; ++i) {
          const Vec3 p(i, j, k), ab = b - a;
          const double t = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
          if ((p - (a + t * ab)).norm() <= r) m(i, j, k) = 1;
        }
  };
  seg(Vec3(24, 4, 6), Vec3(24, 22, 6), 4);
  seg(Vec3(24, 22, 6), Vec3(8, 42, 6), 3);
  seg(Vec3(24, 22, 6), Vec3(40, 42, 6), 3);
  Geometry g = m.geometry();
  g.spacing = {0.5, 0.5, 0.5};
  g.origin = {-10, 20, 5};
  Mask ms(g, 0);
  ms.values() = m.values();
  return build_skeleton_tree(extract_skeleton(ms, {.thinness = 2.0}));
}

/// A file's bytes.
inline std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Voxels within r of the polyline through `pts` (a tube with round caps).
inline Mask tube(const Geometry& g, const std::vector<Vec3>& pts, double r) {
  Mask m(g, 0);
  for (int k = 0; k < g.dims[2]; ++k)
    for (int j = 0; j < g.dims[1]; ++j)
      for (int i = 0; i < g.dims[0]; ++i) {
        const Vec3 p(i, j, k);
        double best = 1e30;
        for (std::size_t s = 0; s + 1 < pts.size(); ++s) {
          const Vec3 ab = pts[s + 1] - pts[s];
          const double t = std::clamp((p - pts[s]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
          best = std::min(best, (p - (pts[s] + t * ab)).norm());
        }
        m(i, j, k) = best <= r;
      }
  return m;
}

/// The tree of a mask at TP tp.
inline SkeletonTree tree_of(const Mask& m, double tp = 2.0) {
  return build_skeleton_tree(extract_skeleton(m, {.thinness = tp}));
}

}  // namespace voxrig::fixtures
