// The small filters: boundary faces counted exactly (outside the grid is background), a Gaussian
// blur that keeps an impulse's mass and symmetry, and roughness that tells a ball from noise.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <vector>

#include "testing.hpp"
#include "voxrig/filter/filter.hpp"

using namespace voxrig;

TEST(Filter, BoundaryFacesAreCountedExactly) {
  Mask m(fixtures::dims(5, 5, 5), 0);
  m(2, 2, 2) = 1;
  EXPECT_EQ(boundary_faces(m), 6u);
  m(3, 2, 2) = 1;  // two voxels share one face
  EXPECT_EQ(boundary_faces(m), 10u);
  Mask corner(fixtures::dims(5, 5, 5), 0);
  corner(0, 0, 0) = 1;  // the grid's edge is background
  EXPECT_EQ(boundary_faces(corner), 6u);
  EXPECT_EQ(boundary_faces(Mask(fixtures::dims(3, 3, 3), 1)), 54u);
  EXPECT_EQ(boundary_faces(Mask(fixtures::dims(3, 3, 3), 0)), 0u);
}

TEST(Filter, BlurKeepsAnImpulsesMassAndSymmetry) {
  Grid<float> g(fixtures::dims(21, 21, 21), 0.0f);
  g(10, 10, 10) = 1.0f;
  const Grid<float> b = gaussian_blur(g, 1.5);
  double sum = 0;
  for (float v : b.values()) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-5);
  EXPECT_FLOAT_EQ(b(9, 10, 10), b(11, 10, 10));
  EXPECT_FLOAT_EQ(b(10, 7, 10), b(10, 10, 13));
  EXPECT_LT(b(10, 10, 12), b(10, 10, 11));
  EXPECT_LT(b(10, 10, 11), b(10, 10, 10));
  // A constant far from the border stays constant; outside the grid counts as 0 at the border.
  const Grid<float> c = gaussian_blur(Grid<float>(fixtures::dims(21, 21, 21), 1.0f), 1.0);
  EXPECT_NEAR(c(10, 10, 10), 1.0f, 1e-5f);
  EXPECT_LT(c(0, 10, 10), 0.75f);
}

TEST(Filter, RoughnessRisesWhenTheSurfaceIsPitted) {
  const Mask ball = fixtures::ball_mask(32, 11);
  // The same ball with every other voxel of its outer shell (in a 3-D checkerboard) removed.
  Mask pitted = ball;
  for (int k = 1; k < 31; ++k)
    for (int j = 1; j < 31; ++j)
      for (int i = 1; i < 31; ++i) {
        const bool shell = ball(i, j, k) && (!ball(i - 1, j, k) || !ball(i + 1, j, k) || !ball(i, j - 1, k) ||
                                             !ball(i, j + 1, k) || !ball(i, j, k - 1) || !ball(i, j, k + 1));
        if (shell && (i + j + k) % 2 == 0) pitted(i, j, k) = 0;
      }
  const double smooth = roughness(ball), rough = roughness(pitted);
  EXPECT_LT(smooth, 0.2);
  EXPECT_GT(rough, 1.4 * smooth) << smooth << " " << rough;  // 0.115 and 0.173
  EXPECT_EQ(roughness(Mask(fixtures::dims(8, 8, 8), 0)), 0.0);
}

namespace {
// Brute force: label the background 6-connected by repeated sweeps of a min label, then fill the
// pieces that touch no face and have at most `max` voxels.
Mask fill_cavities_reference(Mask m, std::size_t max) {
  const int nx = m.nx(), ny = m.ny(), nz = m.nz();
  const std::size_t n = std::size_t(nx) * ny * nz;
  std::vector<std::size_t> lab(n, SIZE_MAX);
  auto id = [&](int x, int y, int z) { return (std::size_t(z) * ny + y) * nx + x; };
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x)
        if (!m(x, y, z)) lab[id(x, y, z)] = id(x, y, z);
  for (bool changed = true; changed;) {
    changed = false;
    for (int z = 0; z < nz; ++z)
      for (int y = 0; y < ny; ++y)
        for (int x = 0; x < nx; ++x) {
          std::size_t& l = lab[id(x, y, z)];
          if (l == SIZE_MAX) continue;
          const int d[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
          for (const auto& o : d) {
            const int a = x + o[0], b = y + o[1], c = z + o[2];
            if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz) continue;
            const std::size_t k = lab[id(a, b, c)];
            if (k < l) l = k, changed = true;
          }
        }
  }
  std::map<std::size_t, std::size_t> size;
  std::set<std::size_t> open;
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const std::size_t l = lab[id(x, y, z)];
        if (l == SIZE_MAX) continue;
        ++size[l];
        if (x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1) open.insert(l);
      }
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        const std::size_t l = lab[id(x, y, z)];
        if (l != SIZE_MAX && !open.count(l) && size[l] <= max) m(x, y, z) = 1;
      }
  return m;
}
}  // namespace

// A thresholded scan's noise holes: enclosed background pieces up to a size are filled; a hole
// that opens to a face (the outside), a larger one, and a diagonal gap (6-connected background,
// the dual of the object's 26) that reaches out stay.
TEST(Filter, FillCavitiesFillsEnclosedHolesUpToTheirSize) {
  Mask m(fixtures::dims(12, 12, 12), 0);
  for (int z = 1; z < 11; ++z)
    for (int y = 1; y < 11; ++y)
      for (int x = 1; x < 11; ++x) m(x, y, z) = 1;
  m(3, 3, 3) = 0;                                      // one voxel
  m(6, 6, 6) = m(7, 6, 6) = 0;                         // two
  for (int x = 2; x < 5; ++x)
    for (int y = 7; y < 10; ++y) m(x, y, 7) = 0;       // nine: larger than 8
  m(8, 2, 2) = m(9, 3, 3) = 0;                         // touching only along an edge: two pieces
  for (int x = 1; x < 5; ++x) m(x, 8, 2) = 0;          // a tunnel from the outside
  Mask f = m;
  EXPECT_EQ(fill_cavities(f, 8), 5u);
  EXPECT_TRUE(f(3, 3, 3) && f(6, 6, 6) && f(7, 6, 6) && f(8, 2, 2) && f(9, 3, 3));
  EXPECT_FALSE(f(3, 8, 7));                            // the nine stay
  for (int x = 1; x < 5; ++x) EXPECT_FALSE(f(x, 8, 2)) << x;
  Mask one = m;
  EXPECT_EQ(fill_cavities(one, 1), 3u);                // the single voxels only
  EXPECT_FALSE(one(6, 6, 6));
  Mask none = m;
  EXPECT_EQ(fill_cavities(none, 0), 0u);
  EXPECT_EQ(none.values(), m.values());
  Mask nine = m;
  EXPECT_EQ(fill_cavities(nine, 9), 14u);
}

TEST(Filter, FillCavitiesEqualsABruteForceLabellingOnRandomMasks) {
  for (std::uint32_t seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution on(0.55 + 0.03 * (seed % 6));
    Mask m(fixtures::dims(9 + int(seed % 4), 10, 8 + int(seed % 3)), 0);
    for (auto& v : m.values()) v = on(rng) ? 1 : 0;
    for (const std::size_t max : {std::size_t(1), std::size_t(3), std::size_t(40)}) {
      Mask fast = m;
      const std::size_t filled = fill_cavities(fast, max);
      const Mask ref = fill_cavities_reference(m, max);
      EXPECT_EQ(fast.values(), ref.values()) << "seed " << seed << " max " << max;
      std::size_t diff = 0;
      for (std::size_t i = 0; i < m.values().size(); ++i) diff += fast.values()[i] != m.values()[i];
      EXPECT_EQ(filled, diff);
    }
  }
}

// The 3x3x3 vote by hand: a lone speck goes, a one-voxel hole in a block fills, a block's
// interior and faces stay, its corners (8 of 27 neighbours) and edges (12 of 27) go.
TEST(Filter, MajorityVoteRemovesSpeckAndFillsAHoleAndKeepsABlocksInside) {
  Mask speck(fixtures::dims(5, 5, 5), 0);
  speck(2, 2, 2) = 1;
  const Mask gone = majority_filter(speck);
  for (const auto v : gone.values()) EXPECT_EQ(v, 0);
  Mask block(fixtures::dims(9, 9, 9), 0);
  for (int z = 1; z < 8; ++z)
    for (int y = 1; y < 8; ++y)
      for (int x = 1; x < 8; ++x) block(x, y, z) = 1;
  block(4, 4, 4) = 0;  // a hole
  const Mask v = majority_filter(block);
  EXPECT_EQ(v(4, 4, 4), 1);
  EXPECT_EQ(v(1, 4, 4), 1);  // a face voxel: 18 of 27
  EXPECT_EQ(v(1, 1, 4), 0);  // an edge voxel: 12 of 27
  EXPECT_EQ(v(1, 1, 1), 0);  // a corner: 8 of 27
  EXPECT_EQ(v(0, 4, 4), 0);  // outside, next to a face: 9 of 27
  EXPECT_EQ(v.geometry().dims, block.geometry().dims);
}

// Against counting each voxel's 27 neighbours, on seeded random masks of odd sizes (the grid's
// faces count as background).
TEST(Filter, MajorityVoteEqualsABruteForceCountOnRandomMasks) {
  for (std::uint32_t seed = 1; seed <= 10; ++seed) {
    std::mt19937 rng(seed);
    std::bernoulli_distribution on(0.3 + 0.05 * (seed % 7));
    Mask m(fixtures::dims(7 + int(seed % 5), 6 + int(seed % 3), 5 + int(seed % 4)), 0);
    for (auto& x : m.values()) x = on(rng) ? 1 : 0;
    const Mask fast = majority_filter(m);
    for (int z = 0; z < m.nz(); ++z)
      for (int y = 0; y < m.ny(); ++y)
        for (int x = 0; x < m.nx(); ++x) {
          int c = 0;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) c += m.at_or(x + dx, y + dy, z + dz) != 0;
          ASSERT_EQ(fast(x, y, z), c >= 14 ? 1 : 0) << "seed " << seed << " at " << x << "," << y << "," << z;
        }
  }
}
