#pragma once
// Shared by the volume reader and writer tests: a temporary folder per test, a geometry with odd
// spacing, origin and a rotated direction, seeded volumes, and geometry comparisons.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "testing.hpp"
#include "voxrig/core/grid.hpp"

namespace voxrig::fixtures {

namespace fs = std::filesystem;
class VolumeIo : public ::testing::Test {
 protected:
  const fixtures::TempDir tmp{"io"};
  const fs::path& dir = tmp.path();
};

inline Geometry odd_geometry() {
  Geometry g = fixtures::dims(7, 5, 4);
  g.spacing = {0.5, 0.75, 2.5};
  g.origin = {-12.5, 3.25, 100};
  // A rotation about z by 90 degrees: axes stay orthonormal (NIfTI keeps those).
  g.direction = {0, -1, 0, 1, 0, 0, 0, 0, 1};
  return g;
}

template <class T>
Grid<T> ramp(const Geometry& g) {
  Grid<T> v(g);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> d(0, 100);
  for (auto& x : v.values()) x = T(d(rng));
  return v;
}

inline void expect_same_geometry(const Geometry& a, const Geometry& b) {
  EXPECT_EQ(a.dims, b.dims);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(a.spacing[std::size_t(i)], b.spacing[std::size_t(i)], 1e-5);
    EXPECT_NEAR(a.origin[std::size_t(i)], b.origin[std::size_t(i)], 1e-4);
  }
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(a.direction[std::size_t(i)], b.direction[std::size_t(i)], 1e-5);
}

inline std::size_t entries(const fs::path& d) {
  return std::size_t(std::distance(fs::directory_iterator(d), fs::directory_iterator()));
}

}  // namespace voxrig::fixtures
