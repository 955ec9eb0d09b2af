#pragma once
// Helpers shared by the tests: small volumes, seeded random volumes, brute-force references.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <random>
#include <string>

#include "voxrig/core/grid.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::fixtures {

/// A fresh folder of this test alone under the system's temporary folder, removed with the
/// object. Its name holds the process id and the running test's name: gtest_discover_tests runs
/// every test as a process of its own, in parallel under ctest -j, so a shared name would let
/// one test read another's files.
class TempDir {
 public:
  explicit TempDir(const std::string& tag = "test") {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = std::filesystem::temp_directory_path() /
            ("voxrig-" + tag + "-" + std::to_string(::getpid()) + "-" + (info ? info->name() : "main"));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
  operator const std::filesystem::path&() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline Geometry dims(int nx, int ny, int nz) {
  Geometry g;
  g.dims = {nx, ny, nz};
  return g;
}

/// Random blobs: each voxel is object with probability p, then smoothed by a majority vote so
/// shapes have interiors (seeded, deterministic).
inline Mask random_mask(int nx, int ny, int nz, unsigned seed, double p = 0.6, int smooth = 1) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution b(p);
  Mask m(dims(nx, ny, nz));
  for (auto& v : m.values()) v = b(rng);
  for (int s = 0; s < smooth; ++s) {
    Mask n = m;
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          int c = 0;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) c += m.at_or(i + dx, j + dy, k + dz, 0);
          n(i, j, k) = c >= 14;
        }
    m = n;
  }
  return m;
}

/// DT by definition: min over background q (inside the grid or the ring just outside it) of
/// N345(p - q). O(N * B); for small grids only.
inline Grid<int> brute_force_dt(const Mask& m) {
  Grid<int> out(m.geometry(), 0);
  std::vector<Index3> bg;
  for (int k = -1; k <= m.nz(); ++k)
    for (int j = -1; j <= m.ny(); ++j)
      for (int i = -1; i <= m.nx(); ++i)
        if (!m.contains(i, j, k) || !m(i, j, k)) bg.push_back({i, j, k});
  for (int k = 0; k < m.nz(); ++k)
    for (int j = 0; j < m.ny(); ++j)
      for (int i = 0; i < m.nx(); ++i) {
        if (!m(i, j, k)) continue;
        int best = 1 << 30;
        for (const auto& q : bg) best = std::min(best, n345(i - q[0], j - q[1], k - q[2]));
        out(i, j, k) = best;
      }
  return out;
}

inline Mask ball_mask(int n, double r) {
  Mask m(dims(n, n, n));
  const double c = (n - 1) / 2.0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        m(i, j, k) = (i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r * r;
  return m;
}

/// A straight tree of n nodes along +x from (4, 8, 8), radius 6, on a 64x32x32 grid with the
/// given spacing.
inline SkeletonTree chain(int n, std::array<double, 3> spacing = {1, 1, 1}) {
  SkeletonTree t;
  t.grid.dims = {64, 32, 32};
  t.grid.spacing = spacing;
  for (int i = 0; i < n; ++i) {
    TreeNode nd;
    nd.voxel = {4 + i, 8, 8};
    nd.position = Vec3(4 + i, 8, 8);
    nd.dt = 6;
    nd.parent = i - 1;
    t.nodes.push_back(nd);
  }
  t.roots = {0};
  return t;
}

}  // namespace voxrig::fixtures
