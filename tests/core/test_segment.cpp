#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

using namespace voxrig;

TEST(Segment, Rules) {
  Grid<std::int16_t> g(fixtures::dims(5, 1, 1));
  g.values() = {-2, 0, 1, 2, 3};
  const AnyGrid a(g);
  EXPECT_EQ(segment(a).values(), (VoxelVector<std::uint8_t>{0, 0, 1, 1, 1}));
  EXPECT_EQ(segment(a, SegmentRule::threshold(2)).values(), (VoxelVector<std::uint8_t>{0, 0, 0, 1, 1}));
  EXPECT_EQ(segment(a, SegmentRule::label(1)).values(), (VoxelVector<std::uint8_t>{0, 0, 1, 0, 0}));
  EXPECT_EQ(segment(a, SegmentRule::threshold(-2)).values(), (VoxelVector<std::uint8_t>{1, 1, 1, 1, 1}));
  EXPECT_THROW(segment(a, SegmentRule::threshold(std::nan(""))), InvalidArgument);
}

TEST(Segment, CountAndBoundingBox) {
  Mask m(fixtures::dims(6, 5, 4));
  EXPECT_FALSE(bounding_box(m).has_value());
  m(1, 2, 3) = 1;
  m(4, 0, 1) = 1;
  EXPECT_EQ(count_nonzero(m), 2u);
  const auto b = bounding_box(m);
  ASSERT_TRUE(b);
  EXPECT_EQ(b->lo, (Index3{1, 0, 1}));
  EXPECT_EQ(b->hi, (Index3{4, 2, 3}));
}

TEST(ComponentMap, LabelsEveryVoxelOfAPieceAlikeAndAgreesWithTheCount) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    Mask m(fixtures::dims(17, 13, 11), 0);
    std::bernoulli_distribution on(0.12);
    for (std::size_t i = 0; i < m.size(); ++i) m.data()[i] = on(rng);
    const ComponentMap cm(m);
    EXPECT_EQ(cm.count(), count_components(m));
    // Brute force: every pair of 26-adjacent object voxels shares a label; background has none.
    for (int k = 0; k < m.nz(); ++k)
      for (int j = 0; j < m.ny(); ++j)
        for (int i = 0; i < m.nx(); ++i) {
          const auto l = cm.label({i, j, k});
          EXPECT_EQ(l.has_value(), m(i, j, k) != 0);
          if (!l) continue;
          EXPECT_LT(*l, cm.count());
          for (int dz = 0; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                const int x = i + dx, y = j + dy, z = k + dz;
                if (x < 0 || y < 0 || x >= m.nx() || y >= m.ny() || z >= m.nz() || !m(x, y, z)) continue;
                EXPECT_EQ(*cm.label({x, y, z}), *l);
              }
        }
    EXPECT_FALSE(cm.label({-1, 0, 0}).has_value());
    EXPECT_FALSE(cm.label({0, 13, 0}).has_value());
  }
}

// `--label 117` on an atlas listed "0, 93, 94, 101, ...": the first labels met in memory order.
// The message now gives how many labels there are, their range, and the smallest and largest.
TEST(Segment, AbsentLabelListsTheLabelsPresentSortedWithTheirRange) {
  Grid<std::uint16_t> g(Geometry{.dims = {8, 8, 8}}, 0);
  const std::uint16_t order[] = {93, 94, 101, 250, 3, 1, 2, 400, 117 + 1, 60, 61, 62, 63, 64, 65};
  for (std::size_t i = 0; i < std::size(order); ++i) g.data()[i * 7] = order[i];
  try {
    (void)segment(AnyGrid(g), SegmentRule::label(117));
    FAIL() << "no error";
  } catch (const InvalidData& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("16 labels from 0 to 400: 0, 1, 2, 3,"), std::string::npos) << m;
    EXPECT_NE(m.find("250, 400"), std::string::npos) << m;
  }
  const auto labels = label_counts(AnyGrid(g));
  ASSERT_TRUE(labels);
  ASSERT_EQ(labels->size(), 16u);
  EXPECT_EQ(labels->front().label, 0);
  EXPECT_EQ(labels->front().voxels, 512u - 15u);
  EXPECT_EQ(labels->back().label, 400);
  EXPECT_FALSE(label_counts(AnyGrid(Grid<float>(Geometry{.dims = {2, 2, 2}}, 0.f))));
}

namespace {

// Every voxel type, random values over its whole range (its extremes included), each rule
// against its definition in double: value > 0, value >= T (and finite), value == L.
template <class T>
void rules_equal_their_definition(unsigned seed) {
  using L = std::numeric_limits<T>;
  std::mt19937_64 rng(seed);
  Geometry g;
  g.dims = {37, 5, 3};
  Grid<T> a(g);
  for (auto& v : a.values()) {
    if constexpr (std::is_integral_v<T>) v = T(std::uniform_int_distribution<long long>(L::min(), L::max())(rng));
    else v = T(std::uniform_real_distribution<double>(-300, 300)(rng));
  }
  a.values()[0] = L::lowest(), a.values()[1] = L::max(), a.values()[2] = T(0), a.values()[3] = T(1);
  const double lo = double(L::lowest()), hi = double(L::max());
  const double values[] = {lo - 1, lo, lo + 0.5, -0.5, 0, 0.5, 1, 2.5, hi - 0.5, hi, hi + 1, 1e300, -1e300, double(a.values()[7])};
  for (const double t : values)
    for (const SegmentRule rule : {SegmentRule::positive(), SegmentRule::threshold(t), SegmentRule::label(t)}) {
      const Mask m = segment_values(AnyGrid(a), rule);
      for (std::size_t i = 0; i < a.size(); ++i) {
        const double x = double(a.values()[i]);
        const bool want = rule.mode == SegmentRule::Mode::positive    ? x > 0
                          : rule.mode == SegmentRule::Mode::threshold ? x >= t && std::isfinite(x)
                                                                      : x == t;
        ASSERT_EQ(m.values()[i], want ? 1 : 0) << "value " << x << ", rule value " << t << ", mode " << int(rule.mode);
      }
    }
}

}  // namespace

TEST(Segment, IntegerComparisonsEqualTheDefinitionOnEveryType) {
  rules_equal_their_definition<std::uint8_t>(1);
  rules_equal_their_definition<std::int8_t>(2);
  rules_equal_their_definition<std::uint16_t>(3);
  rules_equal_their_definition<std::int16_t>(4);
  rules_equal_their_definition<std::uint32_t>(5);
  rules_equal_their_definition<std::int32_t>(6);
  rules_equal_their_definition<float>(7);
  rules_equal_their_definition<double>(8);
}

TEST(Segment, ConsumingOverloadEqualsTheCopyAndLeavesTheVolumeEmpty) {
  Geometry g;
  g.dims = {9, 4, 3};
  g.spacing = {0.5, 1, 2};
  Grid<std::uint8_t> u8(g);
  Grid<std::int16_t> i16(g);
  for (std::size_t i = 0; i < u8.size(); ++i) u8.values()[i] = std::uint8_t(i * 37 % 251), i16.values()[i] = std::int16_t(i % 2 ? -int(i * 37 % 251) : int(i * 37 % 251));
  // 74 is voxel 2's value in both; the odd voxels of the int16 volume are negative.
  for (const SegmentRule rule : {SegmentRule::positive(), SegmentRule::threshold(100), SegmentRule::label(74), SegmentRule::threshold(-20.5)})
    for (const AnyGrid& v : {AnyGrid(u8), AnyGrid(i16)}) {
      const Mask copy = segment(v, rule);
      AnyGrid consumed = v;
      const Mask in_place = segment(std::move(consumed), rule);
      EXPECT_EQ(in_place.values(), copy.values());
      EXPECT_EQ(in_place.geometry(), g);
      EXPECT_EQ(geometry_of(consumed).voxel_count(), 0u);  // the volume's buffer is gone
    }
  // A label the volume lacks still names the labels it holds (the checks read the volume).
  EXPECT_THROW((void)segment(AnyGrid(u8), SegmentRule::label(252)), InvalidData);
}
