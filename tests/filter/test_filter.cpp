// The small filters: boundary faces counted exactly (outside the grid is background), a Gaussian
// blur that keeps an impulse's mass and symmetry, and roughness that tells a ball from noise.
#include <gtest/gtest.h>

#include <cmath>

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
