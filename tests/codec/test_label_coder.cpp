// The label coder: exact round trips on every integer voxel type (label 0 present or absent,
// values at the ends of the type, one value, thin and tiny grids, noise, palettes past the
// context tree, several slabs), one output for any thread count, the .vxs labels payload, and
// damaged bodies refused (never read out of bounds: the sanitizer build runs these).
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <limits>
#include <random>

#include "testing.hpp"
#include "voxrig/codec/label_coder.hpp"
#include "voxrig/codec/vxs.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"

using namespace voxrig;

namespace {

// Blobs of `labels` values drawn from `values` (smooth regions), plus `noise` of random voxels.
template <class T>
Grid<T> blobs(Index3 dims, const std::vector<T>& values, unsigned seed, double noise = 0.0) {
  Geometry g;
  g.dims = dims;
  g.spacing = {0.7, 0.8, 1.9};
  g.origin = {-4, 5, 6};
  Grid<T> out(g);
  std::mt19937 rng(seed);
  std::vector<std::array<double, 4>> seeds;
  for (std::size_t c = 0; c < values.size() * 2; ++c)
    seeds.push_back({std::uniform_real_distribution<double>(0, dims[0])(rng), std::uniform_real_distribution<double>(0, dims[1])(rng),
                     std::uniform_real_distribution<double>(0, dims[2])(rng), double(c % values.size())});
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<std::size_t> pick(0, values.size() - 1);
  for (int k = 0; k < dims[2]; ++k)
    for (int j = 0; j < dims[1]; ++j)
      for (int i = 0; i < dims[0]; ++i) {
        double best = 1e300;
        std::size_t v = 0;
        for (const auto& s : seeds) {
          const double d = (i - s[0]) * (i - s[0]) + (j - s[1]) * (j - s[1]) + (k - s[2]) * (k - s[2]);
          if (d < best) best = d, v = std::size_t(s[3]);
        }
        out(i, j, k) = values[v];
        if (noise > 0 && u(rng) < noise) out(i, j, k) = values[pick(rng)];
      }
  return out;
}

template <class T>
void round_trip(const Grid<T>& g, const std::string& what) {
  const std::vector<std::uint8_t> z = encode_labels(AnyGrid(g));
  const AnyGrid back = decode_labels(z, g.geometry(), Grid<T>::type);
  ASSERT_EQ(type_of(back), Grid<T>::type) << what;
  EXPECT_EQ(std::get<Grid<T>>(back).values(), g.values()) << what;
  EXPECT_EQ(encode_labels(AnyGrid(g)), z) << what << ": coding twice gave other bytes";
}

template <class T>
std::vector<T> some_values(std::size_t n, bool with_zero, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::vector<T> v;
  if (with_zero) v.push_back(T(0));
  v.push_back(std::numeric_limits<T>::max());
  v.push_back(std::numeric_limits<T>::min() == 0 ? T(1) : std::numeric_limits<T>::min());
  std::uniform_int_distribution<long long> d(std::numeric_limits<T>::min(), std::numeric_limits<T>::max());
  while (v.size() < n) {
    const T x = T(d(rng));
    if (std::find(v.begin(), v.end(), x) == v.end() && (with_zero || x != 0)) v.push_back(x);
  }
  return v;
}

template <class T>
void every_shape(const std::string& type) {
  for (const bool zero : {true, false}) {
    const std::string w = type + (zero ? " with 0" : " without 0");
    round_trip(blobs<T>({23, 19, 40}, some_values<T>(7, zero, 1), 2), w + ", 7 labels");
    round_trip(blobs<T>({17, 21, 13}, some_values<T>(3, zero, 3), 4, 0.2), w + ", noise");
    round_trip(blobs<T>({1, 1, 1}, some_values<T>(1, zero, 5), 6), w + ", one voxel");
    round_trip(blobs<T>({1, 37, 1}, some_values<T>(4, zero, 7), 8), w + ", a line along y");
    round_trip(blobs<T>({41, 1, 2}, some_values<T>(4, zero, 9), 10, 0.3), w + ", a thin slab");
  }
}

}  // namespace

TEST(LabelCoder, RoundTripsOnEveryIntegerType) {
  every_shape<std::uint8_t>("uint8");
  every_shape<std::int8_t>("int8");
  every_shape<std::uint16_t>("uint16");
  every_shape<std::int16_t>("int16");
  every_shape<std::uint32_t>("uint32");
  every_shape<std::int32_t>("int32");
}

TEST(LabelCoder, OneValueAndMasksAndManySlabs) {
  Geometry g;
  g.dims = {9, 7, 5};
  round_trip(Grid<std::uint16_t>(g, 4242), "a single value");
  round_trip(Grid<std::uint8_t>(g, 0), "all background");
  // A 0/1 mask (the two-value shortcut) over more slices than one slab holds.
  const Mask ball = blobs<std::uint8_t>({30, 24, 90}, {0, 1}, 11);
  round_trip(ball, "a mask in several slabs");
  round_trip(generate_labels(40, 300, 3), "a dense label map of 300 labels");
}

TEST(LabelCoder, PalettesPastTheContextTree) {
  // 6,000 labels of random uint32 values: 13 index bits, the low ones outside the tree.
  Geometry g;
  g.dims = {40, 30, 20};
  Grid<std::uint32_t> v(g);
  std::mt19937 rng(12);
  std::vector<std::uint32_t> vals(6000);
  for (auto& x : vals) x = rng();
  for (std::size_t i = 0; i < v.size(); ++i) v.data()[i] = vals[(i / 4) % vals.size()];
  round_trip(v, "6000 labels");
}

TEST(LabelCoder, TheBytesDoNotDependOnTheThreadCount) {
  const auto v = generate_labels(48, 120, 5);
  const auto many = encode_labels(AnyGrid(v));
  std::vector<std::uint8_t> one;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = encode_labels(AnyGrid(v));
  }
  EXPECT_EQ(one, many);
}

// Smaller than one byte a voxel by far on smooth labels; a mask of a ball in a few hundred bytes.
TEST(LabelCoder, CodesSmoothLabelsCompactly) {
  const auto v = blobs<std::uint16_t>({48, 48, 48}, some_values<std::uint16_t>(12, true, 13), 14);
  const auto z = encode_labels(AnyGrid(v));
  EXPECT_LT(z.size(), v.size() / 20) << z.size();
}

TEST(LabelCoder, DamagedBodiesAreRefused) {
  const auto v = blobs<std::uint16_t>({20, 18, 36}, some_values<std::uint16_t>(9, true, 15), 16, 0.05);
  const auto z = encode_labels(AnyGrid(v));
  const Geometry& g = v.geometry();
  // Cut anywhere: refused.
  for (std::size_t cut : {std::size_t(0), std::size_t(1), std::size_t(5), z.size() / 3, z.size() / 2, z.size() - 1})
    EXPECT_THROW(decode_labels(std::span(z).first(cut), g, VoxelType::u16), InvalidData) << "cut at " << cut;
  // Another grid or a type too small for the palette.
  Geometry other = g;
  other.dims[2] += 16;
  EXPECT_THROW(decode_labels(z, other, VoxelType::u16), InvalidData);
  EXPECT_THROW(decode_labels(z, g, VoxelType::u8), InvalidData);
  // Flipped bytes: refused, or (where the damage still decodes) some volume, never a crash.
  std::mt19937 rng(17);
  int refused = 0;
  for (int t = 0; t < 300; ++t) {
    auto bad = z;
    bad[rng() % bad.size()] ^= std::uint8_t(1u << (rng() % 8));
    try {
      (void)decode_labels(bad, g, VoxelType::u16);
    } catch (const InvalidData&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 200);
  EXPECT_THROW(encode_labels(AnyGrid(Grid<float>(g))), InvalidArgument);
}

TEST(VxsLabels, CompressLabelsRoundTripsWithItsTypeAndGeometry) {
  const auto v = blobs<std::int16_t>({26, 22, 30}, some_values<std::int16_t>(8, true, 18), 19);
  CompressOptions opt;
  opt.lossless = true;
  const Compressed c = compress_labels(AnyGrid(v), opt);
  EXPECT_EQ(c.info.payload, VxsPayload::labels);
  EXPECT_EQ(c.info.version, 2);
  EXPECT_EQ(c.info.type, VoxelType::i16);
  const Decompressed d = decompress(c.bytes);
  ASSERT_TRUE(d.labels);
  EXPECT_EQ(std::get<Grid<std::int16_t>>(*d.labels).values(), v.values());
  EXPECT_EQ(d.info.grid, v.geometry());
  EXPECT_EQ(d.info.type, VoxelType::i16);
  std::size_t nonzero = 0;
  for (std::size_t i = 0; i < v.size(); ++i) nonzero += v.data()[i] != 0;
  EXPECT_EQ(count_nonzero(d.mask), nonzero);  // negative labels are object voxels too
  EXPECT_EQ(vxs_info(c.bytes).type, VoxelType::i16);
  opt.lossless = false;
  EXPECT_THROW(compress_labels(AnyGrid(v), opt), InvalidArgument);
}

TEST(VxsLabels, WhatKeepsLabels) {
  Geometry g;
  g.dims = {4, 4, 4};
  Grid<std::uint8_t> mask(g, 0);
  mask.data()[3] = 1;
  EXPECT_FALSE(keeps_labels(AnyGrid(mask)));  // a 0/1 mask is an object
  mask.data()[5] = 2;
  EXPECT_TRUE(keeps_labels(AnyGrid(mask)));
  EXPECT_TRUE(keeps_labels(AnyGrid(Grid<std::uint16_t>(g, 7))));
  EXPECT_FALSE(keeps_labels(AnyGrid(Grid<float>(g, 2.0f))));
  Grid<std::uint16_t> many(g);
  for (std::size_t i = 0; i < many.size(); ++i) many.data()[i] = std::uint16_t(i);
  EXPECT_FALSE(keeps_labels(AnyGrid(many), 10));  // more values than labels
}

TEST(VxsLabels, AMaskTakesTheSmallestCandidateLabelsIncluded) {
  const Mask m = blobs<std::uint8_t>({30, 30, 30}, {0, 1}, 20, 0.02);
  CompressOptions opt;
  opt.lossless = true;
  Compressed c = compress(m, opt);
  EXPECT_GT(c.labels_candidate, 0u);
  EXPECT_EQ(c.skeleton_candidate, 0u);  // not tried unless asked
  auto smallest = [](const Compressed& z) {
    std::uint64_t s = ~std::uint64_t(0);
    for (std::uint64_t x : {z.labels_candidate, z.mask_candidate, z.skeleton_candidate, z.bits_candidate})
      if (x) s = std::min(s, x);
    return s;
  };
  EXPECT_EQ(c.bytes.size(), smallest(c));
  opt.lossless_skeleton = true;
  const Compressed with = compress(m, opt);
  EXPECT_GT(with.skeleton_candidate, 0u);
  EXPECT_EQ(with.bytes.size(), smallest(with));
  EXPECT_LE(with.bytes.size(), c.bytes.size());
  const Decompressed d = decompress(c.bytes);
  EXPECT_EQ(d.mask.values(), m.values());
}
