#include <gtest/gtest.h>

#include <random>
#include <set>

#include "testing.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/label_chamfer.hpp"

using namespace voxrig;
using voxrig::fixtures::dims;

namespace {

// A label map of touching blobs: a few seeds grown by a random walk, so labels are
// irregular, touch each other and the grid's faces, and some are split into pieces.
template <class T>
Grid<T> random_labels(int nx, int ny, int nz, unsigned seed, int labels, Geometry g = {}) {
  if (g.dims[0] == 0) g = dims(nx, ny, nz);
  Grid<T> out(g, T(0));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> X(0, nx - 1), Y(0, ny - 1), Z(0, nz - 1), step(-1, 1);
  for (int l = 1; l <= labels; ++l) {
    int x = X(rng), y = Y(rng), z = Z(rng);
    const int walk = int(nx * ny * nz / labels * 0.9);
    for (int s = 0; s < walk; ++s) {
      for (int dz = 0; dz < 2; ++dz)
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx)
            if (out.contains(x + dx, y + dy, z + dz)) out(x + dx, y + dy, z + dz) = T(l * 37);  // spread-out values
      x = std::clamp(x + step(rng), 0, nx - 1), y = std::clamp(y + step(rng), 0, ny - 1), z = std::clamp(z + step(rng), 0, nz - 1);
    }
  }
  return out;
}

// The reference: each label's own chamfer_field on its mask, voxel for voxel.
template <class T>
void expect_each_label_own(const Grid<T>& labels, const ChamferWeights& w, DistanceMethod method) {
  const DistanceField all = label_chamfer_field(AnyGrid(labels), w);
  std::set<T> values(labels.values().begin(), labels.values().end());
  for (const T v : values) {
    if (v == 0) continue;
    Mask m(labels.geometry());
    for (std::size_t i = 0; i < m.size(); ++i) m.data()[i] = labels.data()[i] == v;
    const ChamferField own = chamfer_field(m, w, {.method = method});
    for (int k = 0; k < labels.nz(); ++k)
      for (int j = 0; j < labels.ny(); ++j)
        for (int i = 0; i < labels.nx(); ++i)
          if (labels(i, j, k) == v) {
            ASSERT_EQ(all(i, j, k), own.at(i, j, k)) << "label " << v << " at " << i << "," << j << "," << k;
          }
  }
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels.data()[i] == 0) {
      ASSERT_EQ(all.data()[i], 0);
    }
}

}  // namespace

TEST(LabelChamfer, TwoTouchingBarsAreEachTheirOwnDistance) {
  // Two 3x3 bars side by side: each is background to the other, so both have 3 on their rim and
  // 6 on their axis, as either alone would.
  Grid<std::uint8_t> g(dims(9, 7, 5), 0);
  for (int k = 1; k < 4; ++k)
    for (int j = 1; j < 6; ++j)
      for (int i = 1; i < 7; ++i) g(i, j, k) = i < 4 ? 1 : 2;
  const DistanceField d = label_chamfer_field(AnyGrid(g), ChamferWeights::borgefors345());
  EXPECT_EQ(d(2, 3, 2), 6);
  EXPECT_EQ(d(5, 3, 2), 6);
  EXPECT_EQ(d(3, 3, 2), 3);  // on label 1's face against label 2
  EXPECT_EQ(d(4, 3, 2), 3);
  EXPECT_EQ(d(0, 0, 0), 0);
}

TEST(LabelChamfer, SeededRandomLabelMapsEqualEachLabelsOwnTransform) {
  for (unsigned seed = 1; seed <= 4; ++seed) {
    SCOPED_TRACE(seed);
    expect_each_label_own(random_labels<std::uint32_t>(23, 19, 17, seed, 9), ChamferWeights::borgefors345(), DistanceMethod::two_pass);
    expect_each_label_own(random_labels<std::int16_t>(16, 21, 11, seed + 10, 5), ChamferWeights::borgefors345(), DistanceMethod::peel);
  }
}

TEST(LabelChamfer, AnisotropicWeightsEqualEachLabelsOwnTransform) {
  Geometry g = dims(20, 18, 12);
  g.spacing = {1.0, 1.0, 1.25};  // the 32 x 32 x 40 nm of an EM cutout
  const ChamferWeights w = ChamferWeights::for_spacing(g.spacing);
  ASSERT_FALSE(w.is345());
  for (unsigned seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE(seed);
    expect_each_label_own(random_labels<std::uint16_t>(20, 18, 12, seed, 7, g), w, DistanceMethod::two_pass);
  }
}

TEST(LabelChamfer, FloatMapsAreRefused) {
  Grid<float> g(dims(3, 3, 3), 1.5f);
  EXPECT_THROW(label_chamfer_field(AnyGrid(g), ChamferWeights::borgefors345()), InvalidArgument);
}
