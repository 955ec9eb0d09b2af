#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <random>

#include "testing.hpp"
#include "voxrig/io/raw_io.hpp"
#include "voxrig/io/vdb_io.hpp"
#include "voxrig/codec/vxs.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/tree/tree_io.hpp"

using namespace voxrig;
using voxrig::fixtures::random_mask;

namespace {

// A geometry with nothing at its default: anisotropic, offset, rotated, values that print badly.
Geometry odd_geometry(Index3 dims) {
  Geometry g;
  g.dims = dims;
  g.spacing = {0.1 + 1e-13, 0.7, 1.0 / 3.0};
  g.origin = {-123.456789012345, 1e-300, 3.0e7};
  const double c = std::cos(0.3), s = std::sin(0.3);
  g.direction = {c, -s, 0, s, c, 0, 0, 0, 1};
  return g;
}

Mask noise(Index3 d, unsigned seed, double p) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution b(p);
  Mask m(fixtures::dims(d[0], d[1], d[2]));
  for (auto& v : m.values()) v = b(rng);
  return m;
}

void expect_exact(const Mask& a, const Mask& b) {
  ASSERT_EQ(a.geometry(), b.geometry());  // bit for bit: operator== compares the doubles
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), b.data()));
}

Compressed lossless(const Mask& m, MetricKind metric = MetricKind::chamfer) {
  CompressOptions o;
  o.lossless = true;
  o.skeleton.metric = metric;
  return compress(m, o);
}

}  // namespace

TEST(Vxs, RandomVolumesRoundTripExactlyAndNeverExceedGzip) {
  int cases = 0;
  for (unsigned seed = 1; seed <= 6; ++seed)
    for (double p : {0.35, 0.5, 0.65}) {
      const Index3 d{16 + int(seed) * 5, 20 + int(seed) * 3, 12 + int(seed) * 4};
      for (const bool blobs : {true, false}) {
        Mask m = blobs ? random_mask(d[0], d[1], d[2], seed * 7 + unsigned(p * 100), p, 1)
                       : noise(d, seed * 13 + unsigned(p * 100), p / 3);
        if (count_nonzero(m) == 0) continue;
        SCOPED_TRACE("seed " + std::to_string(seed) + " p " + std::to_string(p) + (blobs ? " blobs" : " noise"));
        // Never larger than gzip -9 of the raw mask (which holds no geometry: the default one here).
        const Compressed plain = lossless(m);
        EXPECT_LE(plain.bytes.size(), anchor_sizes(m).gzip9)
            << "rows " << plain.mask_candidate << ", bits " << plain.bits_candidate << ", skeleton "
            << plain.skeleton_candidate;
        expect_exact(m, decompress(plain.bytes).mask);
        // Exact with a geometry that has nothing at its default.
        m.geometry() = odd_geometry(d);
        const Compressed z = lossless(m);
        const Decompressed back = decompress(z.bytes);
        expect_exact(m, back.mask);
        EXPECT_TRUE(back.info.lossless);
        ++cases;
      }
    }
  EXPECT_EQ(cases, 36);
}

TEST(Vxs, EveryPayloadDecodesToTheSameMask) {
  Mask m = random_mask(30, 26, 22, 5, 0.6, 2);
  m.geometry() = odd_geometry(m.dims());
  expect_exact(m, decode_mask_rows(encode_mask_rows(m), m.geometry()));
  expect_exact(m, decode_mask_bits(encode_mask_bits(m), m.geometry()));
  // The lossless skeleton alone regrows the mask too (what the skeleton payload stores).
  const Skeleton s = extract_skeleton(m, {.lossless = true});
  std::vector<Ball> balls;
  for (const auto& v : s.voxels) balls.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), v.dt});
  expect_exact(m, regrow(m.geometry(), balls, {.metric = s.metric}));
}

TEST(Vxs, BuiltinVolumesLosslessAndSmallerThanEveryAnchor) {
  for (const std::string name : {"insect", "trachea"}) {
    SCOPED_TRACE(name);
    const Mask m = generate(name);
    const Compressed z = lossless(m);
    expect_exact(m, decompress(z.bytes).mask);
    const AnchorSizes a = anchor_sizes(m);
    EXPECT_LT(z.bytes.size(), a.gzip9);
    EXPECT_LT(z.bytes.size(), a.xz9);
    EXPECT_LT(z.bytes.size(), a.nrrd_gzip);
    EXPECT_LT(z.bytes.size(), a.vdb);
  }
}

TEST(Vxs, SkullMaskLosslessAndSmallerThanEveryAnchor) {
  const auto ct = std::filesystem::path(VOXRIG_SOURCE_DIR) / "tests/data/debian/cranium/matrix.dat";
  if (!std::filesystem::exists(ct)) GTEST_SKIP() << "Debian's head CT is not fetched (scripts/setup.sh --test)";
  RawLayout L;
  L.dims = {256, 256, 108};
  L.type = VoxelType::i16;
  L.spacing = {0.9570312, 0.9570312, 1.5};
  const Mask m = segment(read_raw(ct, L), SegmentRule::threshold(226));
  const Compressed z = lossless(m);
  expect_exact(m, decompress(z.bytes).mask);
  const AnchorSizes a = anchor_sizes(m);
  EXPECT_LT(z.bytes.size(), std::min({a.gzip9, a.xz9, a.nrrd_gzip, a.vdb}));
}

TEST(Vxs, LossySkeletonRebuildsTheTreeTheSkeletonCommandBuilds) {
  const Mask m = generate("insect");
  for (const double tp : {1.0, 2.0, 3.0}) {
    CompressOptions o;
    o.skeleton.thinness = tp;
    o.tree.alpha = 0.8;
    const Compressed z = compress(m, o);
    EXPECT_EQ(z.info.payload, VxsPayload::skeleton);
    const Decompressed d = decompress(z.bytes);
    const Skeleton s = extract_skeleton(m, {.thinness = tp});
    const SkeletonTree want = build_skeleton_tree(s, {.alpha = 0.8});
    EXPECT_EQ(tree_to_json(tree_of(d)), tree_to_json(want));
    expect_exact(reconstruct(want), d.mask);
  }
}

TEST(Vxs, LosslessTreeOfAMaskPayloadIsTheLosslessSkeletonTree) {
  const Mask m = generate("trachea");
  const Compressed z = lossless(m);
  ASSERT_EQ(z.info.payload, VxsPayload::mask);
  const SkeletonTree want = build_skeleton_tree(extract_skeleton(m, {.lossless = true}));
  EXPECT_EQ(tree_to_json(tree_of(decompress(z.bytes))), tree_to_json(want));
}

TEST(Vxs, EuclideanAndAnisotropicChamferSkeletonsRoundTrip) {
  Mask m = random_mask(28, 24, 20, 11, 0.6, 2);
  m.geometry().spacing = {0.8, 0.8, 2.0};
  for (const MetricKind k : {MetricKind::euclidean, MetricKind::chamfer}) {
    CompressOptions o;
    o.skeleton.metric = k;
    const Compressed z = compress(m, o);
    ASSERT_EQ(z.info.payload, VxsPayload::skeleton);
    const Decompressed d = decompress(z.bytes);
    EXPECT_EQ(d.info.metric, Metric::for_grid(k, m.geometry()));
    const SkeletonTree want = build_skeleton_tree(extract_skeleton(m, {.metric = k}));
    EXPECT_EQ(tree_to_json(tree_of(d)), tree_to_json(want));
    expect_exact(decompress(lossless(m, k).bytes).mask, m);
  }
}

TEST(Vxs, AFlippedByteAnywhereIsRefused) {
  const Mask m = random_mask(24, 24, 24, 3, 0.6, 1);
  for (const bool ll : {true, false}) {
    CompressOptions o;
    o.lossless = ll;
    const Compressed z = compress(m, o);
    for (std::size_t at = 0; at < z.bytes.size(); ++at)
      for (const std::uint8_t bit : {std::uint8_t(1), std::uint8_t(0x80)}) {
        auto b = z.bytes;
        b[at] ^= bit;
        EXPECT_THROW(decompress(b), InvalidData) << "byte " << at;
      }
  }
}

TEST(Vxs, ATruncatedFileIsRefusedAsTruncated) {
  const Compressed z = lossless(generate("insect"));
  for (std::size_t n = 0; n < z.bytes.size(); n += (n < 64 ? 1 : 97)) {
    const std::span<const std::uint8_t> cut(z.bytes.data(), n);
    try {
      decompress(cut);
      ADD_FAILURE() << n << " bytes read";
    } catch (const InvalidData& e) {
      const std::string what = e.what();
      if (n >= 8) {
        EXPECT_TRUE(what.find("truncated") != std::string::npos) << n << ": " << what;
      }
    }
  }
}

TEST(Vxs, ANewerVersionIsRefusedByName) {
  const Compressed z = lossless(generate("ellipsoid"));
  auto b = z.bytes;
  b[8] = 3, b[9] = 0;  // version 3 (little-endian u16 after the signature), checksum made right
  const std::uint32_t crc = [&] {
    const auto f = b;
    // The CRC-32 of zlib over everything before the last four bytes.
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = 0; i + 4 < f.size(); ++i) {
      c ^= f[i];
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1)));
    }
    return ~c;
  }();
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + std::size_t(i)] = std::uint8_t(crc >> (8 * i));
  try {
    decompress(b);
    FAIL() << "read";
  } catch (const InvalidData& e) {
    EXPECT_NE(std::string(e.what()).find("version 3 is newer"), std::string::npos) << e.what();
  }
}

TEST(Vxs, HostileRowBodiesAreRefusedNotReadPast) {
  const Geometry g = fixtures::dims(9, 7, 5);
  std::mt19937 rng(42);
  int refused = 0;
  for (int t = 0; t < 5000; ++t) {
    std::vector<std::uint8_t> b(std::size_t(rng() % 200));
    for (auto& x : b) x = std::uint8_t(rng() % 12 == 0 ? rng() : rng() % 4);
    try {
      const Mask m = decode_mask_rows(b, g);
      EXPECT_EQ(m.size(), g.voxel_count());
    } catch (const InvalidData&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 4000);
}

TEST(Vxs, EmptyObjectIsRefused) {
  EXPECT_THROW(compress(Mask(fixtures::dims(8, 8, 8))), InvalidData);
}

// Lossless mode skips coding the rows and bits at the full preset where a quick packing shows
// the labels body far smaller. The skip must never change the file: on seeded noise, blobs and
// stripes of every density, the built-in volumes and the skull CT's bone mask, it is byte for
// byte the file that coding every candidate gives.
TEST(Vxs, SkippingHopelessCandidatesNeverChangesTheFile) {
  std::vector<std::pair<std::string, Mask>> cases;
  for (unsigned seed = 1; seed <= 8; ++seed)
    for (const double p : {0.03, 0.2, 0.5, 0.8}) {
      const Index3 d{18 + int(seed) * 7, 15 + int(seed) * 5, 9 + int(seed) * 4};
      const std::string at = " seed " + std::to_string(seed) + " p " + std::to_string(p);
      cases.emplace_back("noise" + at, noise(d, seed * 17 + unsigned(p * 100), p));
      cases.emplace_back("blobs" + at, random_mask(d[0], d[1], d[2], seed * 19 + unsigned(p * 100), p, 2));
      Mask stripes(fixtures::dims(d[0], d[1], d[2]));
      for (int k = 0; k < d[2]; ++k)
        for (int j = 0; j < d[1]; ++j)
          for (int i = 0; i < d[0]; ++i) stripes(i, j, k) = (i / (1 + int(seed % 4)) + j / 3 + k) % 4 == 0;
      cases.emplace_back("stripes" + at, std::move(stripes));
    }
  cases.emplace_back("insect", generate("insect"));
  cases.emplace_back("trachea", generate("trachea"));
  const auto ct = std::filesystem::path(VOXRIG_SOURCE_DIR) / "tests/data/debian/cranium/matrix.dat";
  if (std::filesystem::exists(ct)) {
    RawLayout L;
    L.dims = {256, 256, 108};
    L.type = VoxelType::i16;
    cases.emplace_back("skull CT bone", segment(read_raw(ct, L), SegmentRule::threshold(226)));
  }
  std::size_t skipped = 0;
  for (const auto& [name, m] : cases) {
    if (count_nonzero(m) == 0) continue;
    SCOPED_TRACE(name);
    CompressOptions o;
    o.lossless = true;
    const Compressed quick = compress(m, o);
    o.every_candidate = true;
    const Compressed every = compress(m, o);
    EXPECT_EQ(quick.bytes, every.bytes) << "rows " << every.mask_candidate << ", bits " << every.bits_candidate
                                        << ", labels " << every.labels_candidate;
    EXPECT_GT(every.mask_candidate, 0u);
    skipped += quick.mask_candidate == 0;
  }
  EXPECT_GT(skipped, cases.size() / 4);  // the skip is taken (else the test checks nothing)
}
