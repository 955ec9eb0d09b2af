// The block pieces of the distance transforms and of the skeletal-voxel test, driven here the way a
// chunked engine drives them (blocks of a few voxels, a one-voxel halo, rounds until nothing
// changes), against the whole-volume routines on seeded random volumes: equal bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <queue>
#include <random>
#include <cstring>
#include <vector>

#include "testing.hpp"
#include "voxrig/core/block_halo.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/pipeline/skeletonize.hpp"

using namespace voxrig;
using voxrig::fixtures::random_mask;

namespace {

// A copy of the box [lo, lo + n) of a full-grid array (x fastest), with `pad` voxels around it,
// 0 outside the grid.
template <class T>
std::vector<T> cut(const std::vector<T>& full, const Index3& dims, const Index3& lo, const Index3& n, int pad) {
  const Index3 m{n[0] + 2 * pad, n[1] + 2 * pad, n[2] + 2 * pad};
  std::vector<T> out(std::size_t(m[0]) * m[1] * m[2], T(0));
  for (int z = 0; z < m[2]; ++z)
    for (int y = 0; y < m[1]; ++y)
      for (int x = 0; x < m[0]; ++x) {
        const int gx = lo[0] + x - pad, gy = lo[1] + y - pad, gz = lo[2] + z - pad;
        if (gx < 0 || gy < 0 || gz < 0 || gx >= dims[0] || gy >= dims[1] || gz >= dims[2]) continue;
        out[std::size_t(x) + std::size_t(m[0]) * (y + std::size_t(m[1]) * z)] =
            full[std::size_t(gx) + std::size_t(dims[0]) * (gy + std::size_t(dims[1]) * gz)];
      }
  return out;
}

// Block origins of a grid in blocks of `b` (the last ones shorter).
std::vector<std::pair<Index3, Index3>> blocks(const Index3& dims, const Index3& b) {
  std::vector<std::pair<Index3, Index3>> out;
  for (int z = 0; z < dims[2]; z += b[2])
    for (int y = 0; y < dims[1]; y += b[1])
      for (int x = 0; x < dims[0]; x += b[0])
        out.push_back({{x, y, z}, {std::min(b[0], dims[0] - x), std::min(b[1], dims[1] - y), std::min(b[2], dims[2] - z)}});
  return out;
}


std::size_t at(const Index3& d, int x, int y, int z) { return std::size_t(x) + std::size_t(d[0]) * (y + std::size_t(d[1]) * z); }

// The blocks of a grid cut at the given boundaries per axis (x, y, z): (block index, origin, dims).
struct Tiling {
  std::array<std::vector<int>, 3> cuts;  // starts of the blocks along each axis, then the grid's end
  Index3 count() const { return {int(cuts[0].size()) - 1, int(cuts[1].size()) - 1, int(cuts[2].size()) - 1}; }
  Index3 origin(const Index3& k) const { return {cuts[0][std::size_t(k[0])], cuts[1][std::size_t(k[1])], cuts[2][std::size_t(k[2])]}; }
  Index3 dims(const Index3& k) const {
    Index3 o;
    for (int a = 0; a < 3; ++a) o[a] = cuts[std::size_t(a)][std::size_t(k[a]) + 1] - cuts[std::size_t(a)][std::size_t(k[a])];
    return o;
  }
  std::vector<Index3> all() const {
    std::vector<Index3> out;
    const Index3 c = count();
    for (int z = 0; z < c[2]; ++z)
      for (int y = 0; y < c[1]; ++y)
        for (int x = 0; x < c[0]; ++x) out.push_back({x, y, z});
    return out;
  }
  std::size_t index(const Index3& k) const { return at(count(), k[0], k[1], k[2]); }
};

// Every block's values (cut from a full grid) and shell.
template <class T>
struct Tiled {
  std::vector<std::vector<T>> values, shells;
};
template <class T>
Tiled<T> tile(const std::vector<T>& full, const Index3& d, const Tiling& t) {
  Tiled<T> out;
  for (const Index3& k : t.all()) {
    out.values.push_back(cut(full, d, t.origin(k), t.dims(k), 0));
    out.shells.emplace_back(block_shell_size(t.dims(k)));
    block_shell(t.dims(k), out.values.back().data(), out.shells.back().data());
  }
  return out;
}

// Block k's neighbours' shells and dims, nullptr past the grid.
template <class T>
std::pair<std::array<const T*, 26>, std::array<Index3, 26>> neighbours(const Tiled<T>& b, const Tiling& t, const Index3& k) {
  std::array<const T*, 26> s{};
  std::array<Index3, 26> nd{};
  const Index3 c = t.count();
  for (int i = 0; i < 26; ++i) {
    const Index3 dir = halo_direction(i);
    const Index3 n{k[0] + dir[0], k[1] + dir[1], k[2] + dir[2]};
    if (n[0] < 0 || n[1] < 0 || n[2] < 0 || n[0] >= c[0] || n[1] >= c[1] || n[2] >= c[2]) continue;
    s[std::size_t(i)] = b.shells[t.index(n)].data();
    nd[std::size_t(i)] = t.dims(n);
  }
  return {s, nd};
}

// Irregular cuts of [0, n): blocks of 1 to 5 voxels.
std::vector<int> random_cuts(int n, std::mt19937& rng) {
  std::vector<int> c{0};
  while (c.back() < n) c.push_back(std::min(n, c.back() + 1 + int(rng() % 5)));
  return c;
}

std::vector<double> chunked_edt2(const Mask& m) {
  const Index3 d = m.geometry().dims;
  const auto s2 = squared_spacing(m.geometry().spacing);
  std::vector<double> f(m.size());
  edt_pass_x(d, m.data(), s2[0], f.data());  // the whole grid is one block of whole rows
  // Pass y on blocks of whole y columns, 3 voxels in x and z; pass z likewise.
  for (int axis : {1, 2}) {
    const Index3 b = axis == 1 ? Index3{3, d[1], 3} : Index3{3, 3, d[2]};
    for (const auto& [lo, n] : blocks(d, b)) {
      std::vector<double> blk = cut(f, d, lo, n, 0);
      edt_pass_line(n, axis, s2[std::size_t(axis)], blk.data());
      for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y)
          for (int x = 0; x < n[0]; ++x)
            f[std::size_t(lo[0] + x) + std::size_t(d[0]) * (lo[1] + y + std::size_t(d[1]) * (lo[2] + z))] =
                blk[std::size_t(x) + std::size_t(n[0]) * (y + std::size_t(n[1]) * z)];
    }
  }
  return f;
}

std::vector<std::uint16_t> chunked_chamfer(const Mask& m, const ChamferWeights& w, const Index3& b, int* rounds) {
  const Index3 d = m.geometry().dims;
  std::vector<std::uint16_t> f(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) f[i] = m.data()[i] ? chamfer_unknown(w) : 0;
  *rounds = 0;
  for (bool changed = true; changed; ++*rounds) {
    changed = false;
    std::vector<std::uint16_t> next = f;  // every block reads the previous round (as Dask's tasks do)
    for (const auto& [lo, n] : blocks(d, b)) {
      const std::vector<std::uint16_t> in = cut(f, d, lo, n, 1);
      std::vector<std::uint16_t> out(in.size());
      const Index3 h{n[0] + 2, n[1] + 2, n[2] + 2};
      chamfer_relax_block(h, in.data(), out.data(), w);
      for (int z = 0; z < n[2]; ++z)
        for (int y = 0; y < n[1]; ++y)
          for (int x = 0; x < n[0]; ++x) {
            auto& g = next[std::size_t(lo[0] + x) + std::size_t(d[0]) * (lo[1] + y + std::size_t(d[1]) * (lo[2] + z))];
            const std::uint16_t v = out[std::size_t(x + 1) + std::size_t(h[0]) * (y + 1 + std::size_t(h[1]) * (z + 1))];
            changed |= v != g;
            g = v;
          }
    }
    f.swap(next);
  }
  return f;
}

}  // namespace

TEST(Blockwise, EuclideanPassesOnBlocksEqualTheWholeField) {
  for (unsigned seed : {1u, 2u, 3u}) {
    Mask m = random_mask(17, 13, 11, seed, 0.7, 2);
    m.geometry().spacing = {0.7, 1.0, 1.6};
    const Grid<float> ref = euclidean_distance(m);
    const std::vector<double> f = chunked_edt2(m);
    std::vector<float> got(f.size());
    edt_finish(f.size(), f.data(), got.data());
    ASSERT_EQ(0, std::memcmp(got.data(), ref.data(), got.size() * sizeof(float))) << "seed " << seed;
  }
}

TEST(Blockwise, ChamferRoundsReachTheWholeField) {
  for (const auto& spacing : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{0.6, 1.0, 1.5}}) {
    Mask m = random_mask(19, 14, 12, 7, 0.75, 2);
    m.geometry().spacing = spacing;
    const ChamferWeights w = ChamferWeights::for_spacing(spacing);
    const DistanceField ref = chamfer_field(m, w).to_grid();
    int rounds = 0;
    const auto got = chunked_chamfer(m, w, {3, 4, 5}, &rounds);
    ASSERT_TRUE(std::equal(got.begin(), got.end(), ref.data())) << spacing[0];
    EXPECT_GE(rounds, 3);  // distances crossed blocks
  }
}

TEST(Blockwise, ShellsRebuildTheHaloTheWholeGridHolds) {
  std::mt19937 rng(5);
  const Index3 d{13, 9, 11};
  std::vector<std::uint16_t> full(std::size_t(d[0]) * d[1] * d[2]);
  for (auto& v : full) v = std::uint16_t(1 + rng() % 60000);  // 0 only past the grid
  std::vector<double> fulld(full.begin(), full.end());
  for (auto& v : fulld) v += 0.25;
  for (int trial = 0; trial < 6; ++trial) {
    const Tiling t{{random_cuts(d[0], rng), random_cuts(d[1], rng), random_cuts(d[2], rng)}};
    const Tiled<std::uint16_t> b = tile(full, d, t);
    const Tiled<double> bd = tile(fulld, d, t);
    for (const Index3& k : t.all()) {
      const Index3 n = t.dims(k);
      const std::vector<std::uint16_t> want = cut(full, d, t.origin(k), n, 1);
      std::vector<std::uint16_t> got(want.size(), 7);
      const auto [s, nd] = neighbours(b, t, k);
      block_with_halo(n, b.values[t.index(k)].data(), s, nd, std::uint16_t(0), got.data());
      ASSERT_EQ(want, got) << "block " << k[0] << "," << k[1] << "," << k[2] << " of trial " << trial;
      const std::vector<double> wantd = cut(fulld, d, t.origin(k), n, 1);
      std::vector<double> gotd(wantd.size());
      const auto [sd, ndd] = neighbours(bd, t, k);
      block_with_halo(n, bd.values[t.index(k)].data(), sd, ndd, 0.0, gotd.data());
      ASSERT_EQ(wantd, gotd);
    }
  }
}

TEST(Blockwise, ChamferStartAndShellRoundsReachTheWholeField) {
  std::mt19937 rng(9);
  for (const auto& spacing : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{0.6, 1.0, 1.5}}) {
    for (unsigned seed : {3u, 4u}) {
      Mask m = random_mask(19, 14, 12, seed, 0.8, 2);
      m.geometry().spacing = spacing;
      const Index3 d = m.geometry().dims;
      const ChamferWeights w = ChamferWeights::for_spacing(spacing);
      const DistanceField ref = chamfer_field(m, w).to_grid();
      const Tiling t{{random_cuts(d[0], rng), random_cuts(d[1], rng), random_cuts(d[2], rng)}};
      const std::vector<std::uint8_t> mask(m.data(), m.data() + m.size());
      // Round one: each block from its own mask, the halo unknown toward its neighbours.
      Tiled<std::uint16_t> b;
      Box3 box{{d[0], d[1], d[2]}, {-1, -1, -1}};
      for (const Index3& k : t.all()) {
        const Index3 n = t.dims(k), o = t.origin(k);
        const std::vector<std::uint8_t> mk = cut(mask, d, o, n, 0);
        const Index3 c = t.count();
        const std::array<bool, 6> edge{k[0] == 0, k[0] == c[0] - 1, k[1] == 0, k[1] == c[1] - 1, k[2] == 0, k[2] == c[2] - 1};
        std::vector<std::uint16_t> v(mk.size());
        if (const auto bb = chamfer_block_start(n, mk.data(), edge, w, v.data()))
          for (int a = 0; a < 3; ++a) box.lo[a] = std::min(box.lo[a], o[a] + bb->lo[a]), box.hi[a] = std::max(box.hi[a], o[a] + bb->hi[a]);
        for (std::size_t i = 0; i < v.size(); ++i) ASSERT_EQ(mk[i] == 0, v[i] == 0);  // background alone is 0
        b.values.push_back(std::move(v));
        b.shells.emplace_back(block_shell_size(n));
        block_shell(n, b.values.back().data(), b.shells.back().data());
      }
      const Box3 whole = *bounding_box(m);
      EXPECT_TRUE(whole.lo == box.lo && whole.hi == box.hi);
      // Rounds on every block until none changes; each reads the previous round's shells.
      int rounds = 1;
      for (bool changed = true; changed; ++rounds) {
        ASSERT_LT(rounds, 100);
        changed = false;
        Tiled<std::uint16_t> next = b;
        for (const Index3& k : t.all()) {
          const std::size_t i = t.index(k);
          const auto [s, nd] = neighbours(b, t, k);
          std::vector<std::uint16_t> out(b.values[i].size(), 0xabcd);
          if (chamfer_block_relax(t.dims(k), b.values[i].data(), s, nd, w, out.data())) {
            ASSERT_NE(out, b.values[i]);
            next.values[i] = out;
            block_shell(t.dims(k), out.data(), next.shells[i].data());
            changed = true;
          } else {
            ASSERT_TRUE(std::all_of(out.begin(), out.end(), [](std::uint16_t v) { return v == 0xabcd; }));  // untouched
          }
        }
        b = std::move(next);
      }
      EXPECT_GE(rounds, 3);
      for (const Index3& k : t.all()) {
        const Index3 n = t.dims(k), o = t.origin(k);
        for (int z = 0; z < n[2]; ++z)
          for (int y = 0; y < n[1]; ++y)
            for (int x = 0; x < n[0]; ++x)
              ASSERT_EQ(ref(o[0] + x, o[1] + y, o[2] + z), b.values[t.index(k)][at(n, x, y, z)]) << spacing[2] << " seed " << seed;
      }
    }
  }
}

TEST(Blockwise, EuclideanCodesOnSlabsAndColumnsEqualTheDirectTransform) {
  for (unsigned seed : {1u, 2u}) {
    Mask m = random_mask(17, 13, 11, seed, 0.75, 2);
    m.geometry().spacing = {0.7, 1.0, 1.6};
    const Index3 d = m.geometry().dims;
    for (int y = 0; y < d[1]; ++y)
      for (int x = 0; x < d[0]; ++x) m(x, y, 5) = 0;  // an empty plane
    for (int x = 0; x < d[0]; ++x) m(x, 3, 2) = m(x, 4, 2) = 0;  // and empty rows
    const auto s2 = squared_spacing(m.geometry().spacing);
    const Grid<float> ref = euclidean_distance(m);
    const EuclideanField field = euclidean_field(m);
    // Passes x and y on slabs of 4 planes, into one array of codes (over what was there).
    std::vector<std::uint32_t> codes(m.size(), 0xdeadbeefu);
    const std::size_t plane = std::size_t(d[0]) * d[1];
    for (int z = 0; z < d[2]; z += 4)
      edt_codes_xy({d[0], d[1], std::min(4, d[2] - z)}, m.data() + std::size_t(z) * plane, s2, codes.data() + std::size_t(z) * plane);
    // Pass z on whole z columns of 3 x 2 voxels.
    for (int y = 0; y < d[1]; y += 2)
      for (int x = 0; x < d[0]; x += 3) {
        const Index3 n{std::min(3, d[0] - x), std::min(2, d[1] - y), d[2]};
        std::vector<std::uint32_t> col(std::size_t(n[0]) * n[1] * n[2]);
        for (int z = 0; z < n[2]; ++z)
          for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i) col[at(n, i, j, z)] = codes[at(d, x + i, y + j, z)];
        std::vector<float> got(col.size(), -1.0f);
        std::vector<double> got2(col.size(), -1.0);
        edt_z_from_codes(n, col.data(), s2, got.data());
        edt_z_from_codes(n, col.data(), s2, got2.data());
        // The same column read in place from the slabs (views with the whole grid's strides).
        std::vector<CodeSlab> slabs;
        for (int z = 0; z < d[2]; z += 4)
          slabs.push_back({codes.data() + at(d, x, y, z), std::min(4, d[2] - z), d[0], std::ptrdiff_t(plane)});
        std::vector<float> from_slabs(col.size(), -1.0f);
        edt_z_from_codes(n, slabs, s2, from_slabs.data());
        ASSERT_EQ(0, std::memcmp(from_slabs.data(), got.data(), got.size() * sizeof(float)));
        for (int z = 0; z < n[2]; ++z)
          for (int j = 0; j < n[1]; ++j)
            for (int i = 0; i < n[0]; ++i) {
              const float want = ref(x + i, y + j, z);
              ASSERT_EQ(0, std::memcmp(&want, &got[at(n, i, j, z)], sizeof want)) << seed;  // bit for bit
              ASSERT_EQ(field.at2(x + i, y + j, z), got2[at(n, i, j, z)]);
            }
      }
  }
}

TEST(Blockwise, RelaxNeverWritesTheHaloAndReportsChanges) {
  // A 3x3x3 block: one interior object voxel, halo values 5 and one 0 (background).
  std::vector<std::uint16_t> in(27, 5), out(27);
  in[13] = chamfer_unknown(ChamferWeights::borgefors345());
  in[0] = 0;
  EXPECT_EQ(1u, chamfer_relax_block({3, 3, 3}, in.data(), out.data(), ChamferWeights::borgefors345()));
  EXPECT_EQ(5, out[13]);  // the corner's 0 + 5
  for (int i = 0; i < 27; ++i) {
    if (i != 13) {
      EXPECT_EQ(in[std::size_t(i)], out[std::size_t(i)]);
    }
  }
}

TEST(Blockwise, SkeletonFromBlocksEqualsTheWholeOne) {
  Mask m = random_mask(21, 17, 15, 11, 0.7, 2);
  for (bool euclid : {false, true}) {
    for (bool lossless : {false, true}) {
      if (euclid && lossless) continue;
      SkeletonOptions so;
      so.lossless = lossless;
      so.metric = euclid ? MetricKind::euclidean : MetricKind::chamfer;
      const Skeleton ref = skeleton_from_mask(m, so);
      const Index3 d = m.geometry().dims;
      std::vector<Skeleton> parts;
      if (euclid) {
        const auto f = chunked_edt2(m);
        for (const auto& [lo, n] : blocks(d, {5, 4, 6})) {
          const auto blk = cut(f, d, lo, n, 1);
          parts.push_back(skeleton_of_block(m.geometry(), lo, {n[0] + 2, n[1] + 2, n[2] + 2}, blk.data(), so));
        }
      } else {
        int rounds = 0;
        const auto f = chunked_chamfer(m, ChamferWeights::borgefors345(), {5, 4, 6}, &rounds);
        for (const auto& [lo, n] : blocks(d, {5, 4, 6})) {
          const auto blk = cut(f, d, lo, n, 1);
          parts.push_back(skeleton_of_block(m.geometry(), lo, {n[0] + 2, n[1] + 2, n[2] + 2}, blk.data(),
                                            ChamferWeights::borgefors345(), so));
        }
      }
      std::reverse(parts.begin(), parts.end());  // any order
      const Skeleton got = merge_block_skeletons(std::move(parts));
      ASSERT_EQ(ref.voxels.size(), got.voxels.size()) << euclid << lossless;
      for (std::size_t i = 0; i < ref.voxels.size(); ++i) {
        EXPECT_EQ(ref.voxels[i].voxel, got.voxels[i].voxel);
        EXPECT_EQ(ref.voxels[i].dt, got.voxels[i].dt);
        EXPECT_EQ(ref.voxels[i].score, got.voxels[i].score);
        EXPECT_EQ(ref.voxels[i].cmb, got.voxels[i].cmb);
      }
      EXPECT_EQ(ref.object_voxels, got.object_voxels);
      EXPECT_EQ(ref.thinness_voxels, got.thinness_voxels);
      EXPECT_EQ(ref.cmb_voxels, got.cmb_voxels);
    }
  }
}

TEST(Blockwise, RefusesWhatIsNotLocal) {
  const Mask m = random_mask(6, 6, 6, 3);
  SkeletonOptions so;
  so.lossless = true;
  EXPECT_THROW(check_block_options(Metric::for_grid(MetricKind::euclidean, m.geometry()), so), InvalidArgument);
  so.lossless = false;
  so.thinness = 9;
  EXPECT_THROW(check_block_options(Metric::chamfer345(), so), InvalidArgument);
  EXPECT_THROW(merge_block_skeletons({}), InvalidArgument);
  EXPECT_THROW(edt_pass_line({2, 2, 2}, 0, 1.0, nullptr), InvalidArgument);
}

// One block's relaxation by its definition: every interior voxel's value lowered to the cheapest
// path (mask steps) from any voxel of the block, halo included, whose values stay fixed; values
// above chamfer_unknown() count as it. Dijkstra over the block, against chamfer_relax_block, on
// random blocks with random halo and interior values (background 0, some known, the rest
// unknown), for the <3,4,5> mask (whose one sweep pair is exact) and anisotropic weights.
TEST(Blockwise, RelaxIsTheCheapestPathFromAnyVoxelOfTheBlock) {
  for (const auto& spacing : {std::array<double, 3>{1, 1, 1}, std::array<double, 3>{0.6, 1.0, 1.5}})
    for (unsigned seed = 1; seed <= 12; ++seed) {
      const ChamferWeights w = ChamferWeights::for_spacing(spacing);
      const std::uint16_t unknown = chamfer_unknown(w);
      std::mt19937 rng(seed);
      const Index3 h{4 + int(rng() % 7), 4 + int(rng() % 6), 4 + int(rng() % 5)};
      const int X = h[0], Y = h[1], Z = h[2];
      const std::size_t n = std::size_t(X) * Y * Z;
      std::vector<std::uint16_t> in(n), out(n);
      auto halo = [&](int x, int y, int z) { return x == 0 || y == 0 || z == 0 || x == X - 1 || y == Y - 1 || z == Z - 1; };
      for (int z = 0; z < Z; ++z)
        for (int y = 0; y < Y; ++y)
          for (int x = 0; x < X; ++x) {
            const std::size_t i = std::size_t(x) + std::size_t(X) * (y + std::size_t(Y) * z);
            const unsigned r = rng() % 10;
            in[i] = r == 0 ? 0 : halo(x, y, z) ? std::uint16_t(rng() % 200) : r < 3 ? std::uint16_t(rng() % 300)
                  : r == 3 ? std::uint16_t(unknown + 7) : unknown;
          }
      chamfer_relax_block(h, in.data(), out.data(), w);
      std::vector<int> d(n);
      for (std::size_t i = 0; i < n; ++i) d[i] = std::min<int>(in[i], unknown);
      using Item = std::pair<int, std::size_t>;
      std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
      for (std::size_t i = 0; i < n; ++i) q.push({d[i], i});
      while (!q.empty()) {
        const auto [v, i] = q.top();
        q.pop();
        if (v != d[i]) continue;
        const int x = int(i % X), y = int(i / X % Y), z = int(i / (std::size_t(X) * Y));
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int a = x + dx, b = y + dy, c = z + dz;
              if ((!dx && !dy && !dz) || a < 0 || b < 0 || c < 0 || a >= X || b >= Y || c >= Z || halo(a, b, c)) continue;
              const std::size_t j = std::size_t(a) + std::size_t(X) * (b + std::size_t(Y) * c);
              if (d[j] > v + w(dx, dy, dz)) d[j] = v + w(dx, dy, dz), q.push({d[j], j});
            }
      }
      for (std::size_t i = 0; i < n; ++i)
        ASSERT_EQ(int(out[i]), d[i]) << "spacing " << spacing[2] << " seed " << seed << " voxel " << i;
    }
}
