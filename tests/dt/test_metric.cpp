// The metrics: chamfer weights from the spacing (<3,4,5> on isotropic grids), the chamfer norm
// against its closed form and path costs, the thinness bound of each metric, and the units.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;
using voxrig::fixtures::random_mask;

TEST(ChamferWeights, IsotropicKeeps345AndAnisotropicFollowsStepLengths) {
  EXPECT_TRUE(ChamferWeights::for_spacing({2, 2, 2}).is345());
  const auto w = ChamferWeights::for_spacing({1, 1, 2});
  EXPECT_EQ(w(1, 0, 0), 3);
  EXPECT_EQ(w(0, 0, 1), 6);
  EXPECT_EQ(w(1, 1, 0), 4);
  EXPECT_EQ(w(1, 0, 1), 7);  // round(3 sqrt 5)
  EXPECT_EQ(w(1, 1, 1), 7);  // round(3 sqrt 6)
  EXPECT_EQ(w(-1, 0, -1), 7);
}

TEST(ChamferNorm, EqualsThe345ClosedFormAndBoundsPathCosts) {
  const ChamferNorm n345n(ChamferWeights::borgefors345());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-9, 9);
  for (int t = 0; t < 200; ++t) {
    const double x = u(rng), y = u(rng), z = u(rng);
    EXPECT_NEAR(n345n(x, y, z), n345(x, y, z), 1e-9);
  }
  for (const auto& sp : kSpacings) {
    const auto w = ChamferWeights::for_spacing(sp);
    const ChamferNorm n(w);
    const ChamferDistanceTable table(w, {6, 6, 6});
    for (int z = -6; z <= 6; ++z)
      for (int y = -6; y <= 6; ++y)
        for (int x = -6; x <= 6; ++x) EXPECT_LE(n(x, y, z), table(x, y, z) + 1e-9);
    EXPECT_EQ(table(1, 0, 0), w(1, 0, 0));
    EXPECT_EQ(table(2, 0, 0), 2 * w(1, 0, 0));
  }
}

TEST(AnisotropicChamfer, ThinnessBoundFollowsTheWeights) {
  const Metric m = Metric::for_grid(MetricKind::chamfer, dims(4, 4, 4));
  EXPECT_NEAR(m.max_thinness(), 106.0 / 26, 1e-12);
  Geometry g = dims(4, 4, 4);
  g.spacing = {1, 1, 2};
  const Metric a = Metric::for_grid(MetricKind::chamfer, g);
  EXPECT_EQ(a.name(), "chamfer");
  EXPECT_NEAR(a.max_thinness(), a.weights.mean_step(), 1e-12);
  EXPECT_GT(a.max_thinness(), 106.0 / 26);
}

TEST(Metric, NamesUnitsAndDefaults) {
  Geometry g = dims(4, 4, 4);
  const Metric c = Metric::for_grid(MetricKind::chamfer, g);
  EXPECT_TRUE(c.weights.is345());
  EXPECT_EQ(c.default_thinness(), 2.0);
  EXPECT_NEAR(c.max_thinness(), 106.0 / 26.0, 1e-12);
  EXPECT_NEAR(c.unit_mm(g), 1.0 / 3.0, 1e-12);  // one chamfer unit is a third of a voxel
  g.spacing = {0.5, 0.5, 1.5};
  const Metric e = Metric::for_grid(MetricKind::euclidean, g);
  EXPECT_EQ(e.kind, MetricKind::euclidean);
  EXPECT_NEAR(e.default_thinness(), 2.0 / 3.0 * 0.5, 1e-12);  // 2/3 of the smallest spacing
  EXPECT_EQ(e.unit_mm(g), 1.0);                               // mm
  EXPECT_NE(e.name(), c.name());
}
