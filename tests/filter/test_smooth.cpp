#include <gtest/gtest.h>

#include <algorithm>
#include <queue>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/filter/smooth.hpp"

using namespace voxrig;

namespace {

// Components by breadth-first search over the 26 (or 6) neighbours: the definition.
std::size_t bfs_components(const Mask& m, int conn) {
  Mask seen(m.geometry());
  std::size_t n = 0;
  for (int k = 0; k < m.nz(); ++k)
    for (int j = 0; j < m.ny(); ++j)
      for (int i = 0; i < m.nx(); ++i) {
        if (!m(i, j, k) || seen(i, j, k)) continue;
        ++n;
        std::queue<Index3> q;
        q.push({i, j, k});
        seen(i, j, k) = 1;
        while (!q.empty()) {
          const Index3 p = q.front();
          q.pop();
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                if (conn == 6 && std::abs(dx) + std::abs(dy) + std::abs(dz) != 1) continue;
                const int a = p[0] + dx, b = p[1] + dy, c = p[2] + dz;
                if (m.at_or(a, b, c, 0) && !seen(a, b, c)) seen(a, b, c) = 1, q.push({a, b, c});
              }
        }
      }
  return n;
}

// Largest chessboard distance from a voxel of `a` to the nearest voxel of `b` (capped at 3).
int directed_hausdorff(const Mask& a, const Mask& b) {
  int worst = 0;
  for (int k = 0; k < a.nz(); ++k)
    for (int j = 0; j < a.ny(); ++j)
      for (int i = 0; i < a.nx(); ++i) {
        if (!a(i, j, k)) continue;
        int d = 0;
        for (; d < 3; ++d) {
          bool hit = false;
          for (int dz = -d; dz <= d && !hit; ++dz)
            for (int dy = -d; dy <= d && !hit; ++dy)
              for (int dx = -d; dx <= d && !hit; ++dx) hit = b.at_or(i + dx, j + dy, k + dz, 0);
          if (hit) break;
        }
        worst = std::max(worst, d);
      }
  return worst;
}

}  // namespace

TEST(Components, MatchBreadthFirstSearchOnRandomVolumes) {
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const Mask m = fixtures::random_mask(17 + int(seed % 5), 13 + int(seed % 3), 11, seed, 0.25 + 0.03 * seed, seed % 2);
    EXPECT_EQ(count_components(m, 26), bfs_components(m, 26)) << seed;
    EXPECT_EQ(count_components(m, 6), bfs_components(m, 6)) << seed;
  }
}

TEST(Components, CornerAndEdgeContacts) {
  Mask m(fixtures::dims(5, 5, 5));
  m(0, 0, 0) = m(1, 1, 1) = 1;  // corner contact: one 26-component, two 6-components
  EXPECT_EQ(count_components(m, 26), 1u);
  EXPECT_EQ(count_components(m, 6), 2u);
  m(3, 4, 4) = 1;
  EXPECT_EQ(count_components(m, 26), 2u);
  EXPECT_EQ(count_components(Mask(fixtures::dims(3, 3, 3))), 0u);
  EXPECT_THROW(count_components(m, 18), InvalidArgument);
}

TEST(Smooth, OneVoxelBumpsAndNoiseComeBackWithinAVoxelOfTheCleanObject) {
  const Mask clean = generate_ellipsoid();
  Mask noisy = clean;
  // Candidates: background voxels touching the object by a face (bumps), object voxels touching
  // the background by a face (pits), background voxels with no object voxel within 3 (specks).
  std::vector<Index3> out_surface, in_surface, far;
  for (int k = 1; k + 1 < clean.nz(); ++k)
    for (int j = 1; j + 1 < clean.ny(); ++j)
      for (int i = 1; i + 1 < clean.nx(); ++i) {
        const int inside = clean(i + 1, j, k) + clean(i - 1, j, k) + clean(i, j + 1, k) + clean(i, j - 1, k) +
                           clean(i, j, k + 1) + clean(i, j, k - 1);
        if (!clean(i, j, k) && inside >= 1) out_surface.push_back({i, j, k});
        if (clean(i, j, k) && inside <= 5) in_surface.push_back({i, j, k});
        if (!clean(i, j, k) && inside == 0 && (i * 7 + j * 13 + k * 29) % 997 == 0) {
          bool near = false;
          for (int dz = -3; dz <= 3 && !near; ++dz)
            for (int dy = -3; dy <= 3 && !near; ++dy)
              for (int dx = -3; dx <= 3 && !near; ++dx) near = clean.at_or(i + dx, j + dy, k + dz, 0);
          if (!near) far.push_back({i, j, k});
        }
      }
  std::mt19937 rng(5);
  std::shuffle(out_surface.begin(), out_surface.end(), rng);
  std::shuffle(in_surface.begin(), in_surface.end(), rng);
  std::size_t bumps = 0, pits = 0, specks = 0;
  for (const auto& p : out_surface)
    if (bumps < 150) noisy(p[0], p[1], p[2]) = 1, ++bumps;
  std::vector<Index3> pit_at;
  for (const auto& p : in_surface)
    if (pits < 150 && noisy(p[0], p[1], p[2])) noisy(p[0], p[1], p[2]) = 0, ++pits, pit_at.push_back(p);
  for (const auto& p : far)
    if (specks < 50) noisy(p[0], p[1], p[2]) = 1, ++specks;
  ASSERT_GT(bumps, 100u);
  ASSERT_GT(pits, 100u);
  ASSERT_GT(specks, 20u);
  const SmoothResult r = smooth(noisy);
  EXPECT_LE(directed_hausdorff(r.mask, clean), 1);
  EXPECT_LE(directed_hausdorff(clean, r.mask), 1);
  EXPECT_EQ(r.components_after, 1u);
  EXPECT_GT(r.components_before, 20u);  // the specks
  // Every speck is gone, and most bumps that stick out (one face on the clean object, no other
  // added voxel beside it). A bump stays where it lets a deeper voxel's ball grow to reach it
  // (that ball still lies inside the object: a union of balls keeps it, as an opening by a
  // small ball would); a bump in a step of the voxel staircase is surface, and may stay too.
  std::size_t protruding = 0, left = 0;
  for (int k = 1; k + 1 < clean.nz(); ++k)
    for (int j = 1; j + 1 < clean.ny(); ++j)
      for (int i = 1; i + 1 < clean.nx(); ++i) {
        if (!noisy(i, j, k) || clean(i, j, k)) continue;
        int faces = 0, added_near = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              if (!dx && !dy && !dz) continue;
              const int a = i + dx, b = j + dy, c = k + dz;
              if (std::abs(dx) + std::abs(dy) + std::abs(dz) == 1) faces += clean(a, b, c);
              added_near += noisy(a, b, c) && !clean(a, b, c);
            }
        if (faces > 1 || added_near > 0) continue;
        ++protruding;
        left += r.mask(i, j, k);
      }
  EXPECT_GT(protruding, 60u);
  EXPECT_LE(left * 5, protruding) << left << " of " << protruding << " stayed";
  std::size_t specks_left = 0;
  for (const auto& p : far) specks_left += r.mask(p[0], p[1], p[2]);
  EXPECT_EQ(specks_left, 0u);
  // The report adds up.
  EXPECT_EQ(r.voxels_before + r.added - r.removed, r.voxels_after);
  EXPECT_GT(r.added, 0u);  // pits filled
}

TEST(Smooth, TheLocalFillEqualsRegrowingTheBackground) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    Mask m = fixtures::random_mask(26 + int(seed), 22, 20, seed * 3, 0.5 + 0.02 * seed, 1);
    if (seed % 2) m.geometry().spacing = {0.8, 0.8, 1.7};  // anisotropic chamfer weights
    for (const double floor : {3.0, 4.0, 7.0}) {
      const SmoothResult a = smooth(m, {.min_radius = floor});
      const SmoothResult b = smooth(m, {.min_radius = floor, .fill_by_regrowth = true});
      EXPECT_TRUE(std::equal(a.mask.data(), a.mask.data() + a.mask.size(), b.mask.data())) << seed << " " << floor;
      EXPECT_GT(a.added, 0u);
    }
  }
}

TEST(Smooth, WithoutFillOnlyRemoves) {
  const Mask m = fixtures::random_mask(30, 30, 30, 9, 0.55, 1);
  const SmoothResult r = smooth(m, {.fill = false});
  EXPECT_EQ(r.added, 0u);
  EXPECT_GT(r.removed, 0u);
  for (std::size_t i = 0; i < m.size(); ++i) ASSERT_LE(r.mask.data()[i], m.data()[i]);
}

TEST(Smooth, BadOptionsAndEmptyObjectsAreRefused) {
  const Mask m = generate_ellipsoid();
  EXPECT_THROW(smooth(m, {.skeleton = {.thinness = -1}}), InvalidArgument);
  EXPECT_THROW(smooth(m, {.skeleton = {.thinness = 5}}), InvalidArgument);
  EXPECT_THROW(smooth(m, {.min_radius = std::nan("")}), InvalidArgument);
  EXPECT_THROW(smooth(Mask(fixtures::dims(8, 8, 8))), InvalidData);
}
