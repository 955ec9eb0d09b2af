#include "voxrig/dt/chamfer345.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define VOXRIG_X86 1
#endif

#include "voxrig/core/block_halo.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig {

namespace {

using u16 = std::uint16_t;
constexpr u16 kInf = 65535 - 24;  // + 24 (the largest offset the scans add) still fits in 16 bits

inline u16 mn(u16 a, u16 b) { return a < b ? a : b; }

// Forward half of the 3x3x3 mask for one row, except the x-1 term.
// p0,p1,p2: rows y-1,y,y+1 of slice z-1; c0: row y-1 of slice z. All padded in x.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define VOXRIG_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define VOXRIG_CLONES
#endif

VOXRIG_CLONES
void row_pass(u16* __restrict cur, const u16* __restrict p0, const u16* __restrict p1,
              const u16* __restrict p2, const u16* __restrict c0, int X) {
  for (int x = 1; x < X - 1; ++x) {
    u16 m = cur[x];
    m = mn(m, u16(p0[x - 1] + 5));
    m = mn(m, u16(p0[x] + 4));
    m = mn(m, u16(p0[x + 1] + 5));
    m = mn(m, u16(p1[x - 1] + 4));
    m = mn(m, u16(p1[x] + 3));
    m = mn(m, u16(p1[x + 1] + 4));
    m = mn(m, u16(p2[x - 1] + 5));
    m = mn(m, u16(p2[x] + 4));
    m = mn(m, u16(p2[x + 1] + 5));
    m = mn(m, u16(c0[x - 1] + 4));
    m = mn(m, u16(c0[x] + 3));
    m = mn(m, u16(c0[x + 1] + 4));
    cur[x] = m;
  }
}

// The x-1 term is a running minimum along the row: d[x] = min(d[x], d[x-1] + 3), which equals
// d'[x] = min over t <= x of d[t] + 3(x - t). Scalar, it is a dependency chain of a few cycles a
// voxel; the SIMD version below computes it 8 voxels at a time as a prefix minimum of
// d[t] + 3(7 - t) within the block (three shift-and-min steps), carrying the block's last value.
inline void scan_forward_scalar(u16* cur, int from, int X, u16 prev) {
  for (int x = from; x < X - 1; ++x) {
    const u16 v = mn(cur[x], u16(prev + 3));
    cur[x] = v;
    prev = v;
  }
}

inline void scan_backward_scalar(u16* cur, int from, u16 prev) {
  for (int x = from; x >= 1; --x) {
    const u16 v = mn(cur[x], u16(prev + 3));
    cur[x] = v;
    prev = v;
  }
}

#ifdef VOXRIG_X86
__attribute__((target("sse4.1"))) void scan_forward_sse(u16* cur, int X) {
  const __m128i ramp = _mm_setr_epi16(21, 18, 15, 12, 9, 6, 3, 0);  // 3 (7 - lane)
  const __m128i step = _mm_setr_epi16(3, 6, 9, 12, 15, 18, 21, 24);  // 3 (lane + 1)
  const __m128i fill1 = _mm_setr_epi16(-1, 0, 0, 0, 0, 0, 0, 0);
  const __m128i fill2 = _mm_setr_epi16(-1, -1, 0, 0, 0, 0, 0, 0);
  const __m128i fill4 = _mm_setr_epi16(-1, -1, -1, -1, 0, 0, 0, 0);
  u16 carry = cur[0];
  int x = 1;
  for (; x + 8 <= X - 1; x += 8) {
    __m128i g = _mm_add_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(cur + x)), ramp);
    g = _mm_min_epu16(g, _mm_or_si128(_mm_slli_si128(g, 2), fill1));
    g = _mm_min_epu16(g, _mm_or_si128(_mm_slli_si128(g, 4), fill2));
    g = _mm_min_epu16(g, _mm_or_si128(_mm_slli_si128(g, 8), fill4));
    __m128i f = _mm_sub_epi16(g, ramp);
    f = _mm_min_epu16(f, _mm_add_epi16(_mm_set1_epi16(short(carry)), step));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cur + x), f);
    carry = u16(_mm_extract_epi16(f, 7));
  }
  scan_forward_scalar(cur, x, X, carry);
}

__attribute__((target("sse4.1"))) void scan_backward_sse(u16* cur, int X) {
  const __m128i ramp = _mm_setr_epi16(0, 3, 6, 9, 12, 15, 18, 21);   // 3 lane
  const __m128i step = _mm_setr_epi16(24, 21, 18, 15, 12, 9, 6, 3);  // 3 (8 - lane)
  const __m128i fill1 = _mm_setr_epi16(0, 0, 0, 0, 0, 0, 0, -1);
  const __m128i fill2 = _mm_setr_epi16(0, 0, 0, 0, 0, 0, -1, -1);
  const __m128i fill4 = _mm_setr_epi16(0, 0, 0, 0, -1, -1, -1, -1);
  u16 carry = cur[X - 1];
  int x = X - 2;  // block covers x-7 .. x
  for (; x - 7 >= 1; x -= 8) {
    u16* p = cur + x - 7;
    __m128i g = _mm_add_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)), ramp);
    g = _mm_min_epu16(g, _mm_or_si128(_mm_srli_si128(g, 2), fill1));
    g = _mm_min_epu16(g, _mm_or_si128(_mm_srli_si128(g, 4), fill2));
    g = _mm_min_epu16(g, _mm_or_si128(_mm_srli_si128(g, 8), fill4));
    __m128i f = _mm_sub_epi16(g, ramp);
    f = _mm_min_epu16(f, _mm_add_epi16(_mm_set1_epi16(short(carry)), step));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(p), f);
    carry = u16(_mm_extract_epi16(f, 0));
  }
  scan_backward_scalar(cur, x, carry);
}

const bool kHasSse41 = __builtin_cpu_supports("sse4.1");
#endif

inline void scan_forward(u16* cur, int X) {
#ifdef VOXRIG_X86
  if (kHasSse41) return scan_forward_sse(cur, X);
#endif
  scan_forward_scalar(cur, 1, X, cur[0]);
}

inline void scan_backward(u16* cur, int X) {
#ifdef VOXRIG_X86
  if (kHasSse41) return scan_backward_sse(cur, X);
#endif
  scan_backward_scalar(cur, X - 2, cur[X - 1]);
}

// The box stored: bounding box of the object grown by one voxel; the outer layer stays 0.
// `spans`, when given, receives each row's object range [lo, hi] in stored x (lo > hi: none).
ChamferField init_field(const Mask& mask, const Box3& b, u16 inf, std::vector<std::array<int, 2>>* spans = nullptr) {
  ChamferField f;
  f.grid = mask.geometry();
  f.offset = {b.lo[0] - 1, b.lo[1] - 1, b.lo[2] - 1};
  f.dims = {b.hi[0] - b.lo[0] + 3, b.hi[1] - b.lo[1] + 3, b.hi[2] - b.lo[2] + 3};
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  f.d.resize(std::size_t(X) * Y * Z);  // uninitialised: every element is written below
  if (spans) spans->assign(std::size_t(Y) * Z, {1, 0});
  const int w = X - 2;
  for (int z = 0; z < Z; ++z)
    for (int y = 0; y < Y; ++y) {
      u16* dst = &f.d[f.index(0, y, z)];
      if (z == 0 || y == 0 || z == Z - 1 || y == Y - 1) {
        std::memset(dst, 0, sizeof(u16) * std::size_t(X));
        continue;
      }
      const std::uint8_t* src = &mask(b.lo[0], y + f.offset[1], z + f.offset[2]);
      dst[0] = 0;
      for (int i = 0; i < w; ++i) dst[i + 1] = src[i] ? inf : 0;
      dst[X - 1] = 0;
      if (spans) {
        const int lo = first_nonzero(src, w);
        if (lo < w) (*spans)[std::size_t(z) * Y + y] = {lo + 1, last_nonzero(src, w) + 1};
      }
    }
  return f;
}

// Each row is processed over its object span only: voxels outside it are background, stay 0, and
// enter the scans as the carry (the row seen from a - 1 to b + 1 is a row of its own).
void two_pass(ChamferField& f, const std::vector<std::array<int, 2>>& spans, Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  u16* d = f.d.data();
  auto row = [&](int y, int z) { return d + (std::size_t(z) * Y + y) * X; };
  for (int z = 1; z < Z - 1; ++z) {
    for (int y = 1; y < Y - 1; ++y) {
      const auto [a, b] = spans[std::size_t(z) * Y + y];
      if (a > b) continue;
      const int o = a - 1, n = b - a + 3;
      u16* cur = row(y, z) + o;
      row_pass(cur, row(y - 1, z - 1) + o, row(y, z - 1) + o, row(y + 1, z - 1) + o, row(y - 1, z) + o, n);
      scan_forward(cur, n);
    }
    if ((z & 15) == 0) {
      progress.check();
      progress.update("distance", 0.5 * z / Z);
    }
  }
  for (int z = Z - 2; z >= 1; --z) {
    for (int y = Y - 2; y >= 1; --y) {
      const auto [a, b] = spans[std::size_t(z) * Y + y];
      if (a > b) continue;
      const int o = a - 1, n = b - a + 3;
      u16* cur = row(y, z) + o;
      row_pass(cur, row(y + 1, z + 1) + o, row(y, z + 1) + o, row(y - 1, z + 1) + o, row(y + 1, z) + o, n);
      scan_backward(cur, n);
    }
    if ((z & 15) == 0) {
      progress.check();
      progress.update("distance", 0.5 + 0.5 * (Z - z) / Z);
    }
  }
}

struct Steps {
  std::ptrdiff_t off[26];
  int w[26];
  int n = 0;
};
Steps steps_of(const ChamferField& f) {
  Steps s;
  const int X = f.dims[0], Y = f.dims[1];
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        s.off[s.n] = dx + std::ptrdiff_t(X) * (dy + std::ptrdiff_t(Y) * dz);
        s.w[s.n] = f.weights(dx, dy, dz);
        ++s.n;
      }
  return s;
}

// Label-correcting propagation from a front until nothing changes.
void propagate(ChamferField& f, std::vector<std::size_t> front, Progress& progress) {
  u16* d = f.d.data();
  const Steps st = steps_of(f);
  std::vector<std::size_t> next;
  std::vector<std::uint8_t> queued(f.d.size(), 0);
  std::size_t rounds = 0;
  while (!front.empty()) {
    next.clear();
    for (std::size_t p : front) {
      const int dp = d[p];
      for (int q = 0; q < 26; ++q) {
        const std::size_t r = p + st.off[q];
        const int cand = dp + st.w[q];
        if (d[r] > cand) {  // background (0) never changes
          d[r] = u16(cand);
          if (!queued[r]) {
            queued[r] = 1;
            next.push_back(r);
          }
        }
      }
    }
    for (std::size_t r : next) queued[r] = 0;
    front.swap(next);
    if ((++rounds & 7) == 0) {
      progress.check();
      progress.update("distance", 0.5);
    }
  }
}

void peel(ChamferField& f, Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  u16* d = f.d.data();
  const Steps st = steps_of(f);
  // Pass 1: boundary voxels get the weight of their nearest kind of background neighbour.
  std::vector<std::size_t> front;
  for (int z = 1; z < Z - 1; ++z)
    for (int y = 1; y < Y - 1; ++y)
      for (int x = 1; x < X - 1; ++x) {
        const std::size_t p = x + std::size_t(X) * (y + std::size_t(Y) * z);
        if (d[p] == 0) continue;
        int best = d[p];
        for (int q = 0; q < 26; ++q)
          if (d[p + st.off[q]] == 0) best = std::min(best, st.w[q]);
        if (best != d[p]) {
          d[p] = u16(best);
          front.push_back(p);
        }
      }
  // Pass 2: propagate the boundary inwards until no value changes.
  propagate(f, std::move(front), progress);
}

// Two raster passes with any weights (scalar), then a verifying sweep that re-propagates from
// every voxel whose neighbour could still lower it.
// The forward and the backward sweep of any mask over the box's interior (the outer layer is read,
// never written).
void generic_sweeps(ChamferField& f, Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  u16* d = f.d.data();
  const Steps st = steps_of(f);
  // Steps 0..12 come before the centre in raster order (forward half), 13..25 after it.
  auto sweep = [&](int q0, int q1, int z, int y, int x) {
    const std::size_t p = x + std::size_t(X) * (y + std::size_t(Y) * z);
    int m = d[p];
    if (m == 0) return;
    for (int q = q0; q < q1; ++q) m = std::min(m, int(d[p + st.off[q]]) + st.w[q]);
    d[p] = u16(m);
  };
  for (int z = 1; z < Z - 1; ++z) {
    for (int y = 1; y < Y - 1; ++y)
      for (int x = 1; x < X - 1; ++x) sweep(0, 13, z, y, x);
    if ((z & 15) == 0) progress.check();
  }
  progress.update("distance", 0.4);
  for (int z = Z - 2; z >= 1; --z) {
    for (int y = Y - 2; y >= 1; --y)
      for (int x = X - 2; x >= 1; --x) sweep(13, 26, z, y, x);
    if ((z & 15) == 0) progress.check();
  }
  progress.update("distance", 0.8);
}

void two_pass_generic(ChamferField& f, Progress& progress) {
  generic_sweeps(f, progress);
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  const u16* d = f.d.data();
  const Steps st = steps_of(f);
  std::vector<std::size_t> front;
  for (int z = 1; z < Z - 1; ++z)
    for (int y = 1; y < Y - 1; ++y)
      for (int x = 1; x < X - 1; ++x) {
        const std::size_t p = x + std::size_t(X) * (y + std::size_t(Y) * z);
        const int dp = d[p];
        if (dp == 0) continue;
        for (int q = 0; q < 26; ++q) {
          const int dq = d[p + st.off[q]];
          if (dq > dp + st.w[q]) {
            front.push_back(p);
            break;
          }
        }
      }
  propagate(f, std::move(front), progress);
}

}  // namespace

std::uint16_t ChamferField::at(int i, int j, int k) const {
  i -= offset[0], j -= offset[1], k -= offset[2];
  if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) return 0;
  return d[index(i, j, k)];
}

DistanceField ChamferField::to_grid() const {
  if (d.empty()) return DistanceField(grid, 0);
  // One write pass over the output: rows outside the stored box are zero.
  DistanceField out(grid, DistanceField::Uninitialized{});
  const int nx = grid.dims[0];
  const int x0 = offset[0] + 1, w = dims[0] - 2;
  for (int k = 0; k < grid.dims[2]; ++k)
    for (int j = 0; j < grid.dims[1]; ++j) {
      u16* row = &out(0, j, k);
      const int y = j - offset[1], z = k - offset[2];
      if (y < 1 || z < 1 || y >= dims[1] - 1 || z >= dims[2] - 1) {
        std::memset(row, 0, sizeof(u16) * std::size_t(nx));
        continue;
      }
      std::memset(row, 0, sizeof(u16) * std::size_t(x0));
      std::memcpy(row + x0, &d[index(1, y, z)], sizeof(u16) * std::size_t(w));
      std::memset(row + x0 + w, 0, sizeof(u16) * std::size_t(nx - x0 - w));
    }
  return out;
}

std::uint16_t chamfer_unknown(const ChamferWeights& w) { return w.is345() ? kInf : u16(65535 - w.max_weight() - 1); }

void check_chamfer_fits(const ChamferWeights& weights, const Box3& box) {
  // The largest DT: along each axis the background pad is at most half the box away.
  long bound = std::numeric_limits<long>::max();
  for (int a = 0; a < 3; ++a) {
    const int step[3] = {a == 0, a == 1, a == 2};
    const long half = (box.hi[a] - box.lo[a] + 2) / 2 + 1;
    bound = std::min(bound, long(weights(step[0], step[1], step[2])) * half);
  }
  if (bound >= chamfer_unknown(weights))
    throw InvalidData("the object is too thick for a 16-bit chamfer distance with weights up to " +
                      std::to_string(weights.max_weight()) + " (use the Euclidean metric)");
}

namespace {

// The relaxation of a block with its halo, in place (values above chamfer_unknown() taken as it).
void relax_in_place(const Index3& dims, u16* out, const ChamferWeights& w) {
  const int X = dims[0], Y = dims[1], Z = dims[2];
  const std::size_t n = std::size_t(X) * std::size_t(Y) * std::size_t(Z);
  if (X < 3 || Y < 3 || Z < 3) return;  // no interior
  const u16 unknown = chamfer_unknown(w);
  // A field over the block: the halo is its outer layer, which neither sweep writes.
  ChamferField f;
  f.dims = dims;
  f.weights = w;
  f.d = VoxelVector<u16>::borrow(out, n, nullptr);
  for (std::size_t i = 0; i < n; ++i)
    if (out[i] > unknown) out[i] = unknown;  // any larger value means the same: not known yet
  const bool fast = w.is345();
  std::vector<std::array<int, 2>> spans;
  if (fast) {
    spans.assign(std::size_t(Y) * Z, {1, 0});
    for (int z = 1; z < Z - 1; ++z)
      for (int y = 1; y < Y - 1; ++y) {
        const u16* row = &out[f.index(0, y, z)];
        int lo = 1, hi = X - 2;
        while (lo <= hi && row[lo] == 0) ++lo;
        while (hi >= lo && row[hi] == 0) --hi;
        spans[std::size_t(z) * Y + y] = {lo, hi};
      }
  }
  // For <3,4,5> one sweep pair is exact: a cheapest path can be taken monotone in each axis (its
  // steps share the signs of its displacement), so its steps reorder, inside the box of its ends,
  // into those the forward sweep follows and then those the backward sweep follows; from any
  // sources with any values. (A second pair here only confirmed it, and with its copy of the block
  // it took more time than the first; tests/pipeline/test_blockwise.cpp checks against Dijkstra.)
  // Other weights: sweep pairs until one changes nothing, the copy for the check in a buffer kept
  // by the thread, so a round of blocks does not map fresh pages for it each time.
  if (fast) {
    two_pass(f, spans, null_progress());
  } else {
    thread_local std::vector<u16> before;
    before.resize(n);
    for (;;) {
      std::memcpy(before.data(), out, n * sizeof(u16));
      generic_sweeps(f, null_progress());
      if (std::memcmp(before.data(), out, n * sizeof(u16)) == 0) break;
    }
  }
}

}  // namespace

std::size_t chamfer_relax_block(const Index3& dims, const std::uint16_t* in, std::uint16_t* out, const ChamferWeights& w) {
  const std::size_t n = std::size_t(dims[0]) * std::size_t(dims[1]) * std::size_t(dims[2]);
  std::memcpy(out, in, n * sizeof(u16));
  if (dims[0] < 3 || dims[1] < 3 || dims[2] < 3) return 0;  // no interior
  relax_in_place(dims, out, w);
  const u16 unknown = chamfer_unknown(w);
  std::size_t changed = 0;
  for (std::size_t i = 0; i < n; ++i) changed += out[i] != std::min(in[i], unknown);
  return changed;
}

namespace {

// The block's halo buffer of the calling thread, (nx+2) (ny+2) (nz+2) values: reused by the
// rounds' blocks, so a block maps no fresh pages for it.
std::vector<u16>& halo_buffer(const Index3& dims) {
  thread_local std::vector<u16> buf;
  buf.resize(std::size_t(dims[0] + 2) * std::size_t(dims[1] + 2) * std::size_t(dims[2] + 2));
  return buf;
}

}  // namespace

std::optional<Box3> chamfer_block_start(const Index3& dims, const std::uint8_t* mask, const std::array<bool, 6>& at_grid_edge,
                                        const ChamferWeights& w, std::uint16_t* out) {
  const int X = dims[0], Y = dims[1], Z = dims[2];
  const Index3 p{X + 2, Y + 2, Z + 2};
  std::vector<u16>& buf = halo_buffer(dims);
  const u16 unknown = chamfer_unknown(w);
  std::optional<Box3> box;
  auto at = [&](int x, int y, int z) -> u16& { return buf[(std::size_t(z) * p[1] + std::size_t(y)) * p[0] + std::size_t(x)]; };
  auto halo = [&](int x, int y, int z) -> u16 {  // 0 past the grid, unknown toward a neighbour
    const bool past = (x == 0 && at_grid_edge[0]) || (x == X + 1 && at_grid_edge[1]) || (y == 0 && at_grid_edge[2]) ||
                      (y == Y + 1 && at_grid_edge[3]) || (z == 0 && at_grid_edge[4]) || (z == Z + 1 && at_grid_edge[5]);
    return past ? 0 : unknown;
  };
  for (int z = 0; z < p[2]; ++z)
    for (int y = 0; y < p[1]; ++y) {
      if (z == 0 || y == 0 || z == Z + 1 || y == Y + 1) {
        for (int x = 0; x < p[0]; ++x) at(x, y, z) = halo(x, y, z);
        continue;
      }
      at(0, y, z) = halo(0, y, z);
      at(X + 1, y, z) = halo(X + 1, y, z);
      const std::uint8_t* m = mask + (std::size_t(z - 1) * Y + std::size_t(y - 1)) * X;
      u16* row = &at(1, y, z);
      for (int x = 0; x < X; ++x) row[x] = m[x] ? unknown : 0;
      const int lo = first_nonzero(m, X);
      if (lo < X) {
        const Box3 b{{lo, y - 1, z - 1}, {last_nonzero(m, X), y - 1, z - 1}};
        if (!box) box = b;
        for (int a = 0; a < 3; ++a) box->lo[a] = std::min(box->lo[a], b.lo[a]), box->hi[a] = std::max(box->hi[a], b.hi[a]);
      }
    }
  relax_in_place(p, buf.data(), w);
  for (int z = 0; z < Z; ++z)
    for (int y = 0; y < Y; ++y)
      std::memcpy(out + (std::size_t(z) * Y + std::size_t(y)) * X, &at(1, y + 1, z + 1), std::size_t(X) * sizeof(u16));
  return box;
}

bool chamfer_block_relax(const Index3& dims, const std::uint16_t* values, const std::array<const std::uint16_t*, 26>& shells,
                         const std::array<Index3, 26>& neighbour_dims, const ChamferWeights& w, std::uint16_t* out) {
  const int X = dims[0], Y = dims[1], Z = dims[2];
  std::vector<u16>& buf = halo_buffer(dims);
  block_with_halo(dims, values, shells, neighbour_dims, u16(0), buf.data());
  const Index3 p{X + 2, Y + 2, Z + 2};
  relax_in_place(p, buf.data(), w);
  auto row = [&](int y, int z) { return &buf[((std::size_t(z) + 1) * p[1] + std::size_t(y) + 1) * p[0] + 1]; };
  bool changed = false;
  for (int z = 0; z < Z && !changed; ++z)
    for (int y = 0; y < Y && !changed; ++y)
      changed = std::memcmp(row(y, z), values + (std::size_t(z) * Y + std::size_t(y)) * X, std::size_t(X) * sizeof(u16)) != 0;
  if (!changed) return false;
  for (int z = 0; z < Z; ++z)
    for (int y = 0; y < Y; ++y) std::memcpy(out + (std::size_t(z) * Y + std::size_t(y)) * X, row(y, z), std::size_t(X) * sizeof(u16));
  return true;
}

ChamferField chamfer345_field(const Mask& mask, const Chamfer345Options& opt, Progress& progress) {
  return chamfer_field(mask, ChamferWeights::borgefors345(), opt, progress);
}

ChamferField chamfer_field(const Mask& mask, const ChamferWeights& weights, const Chamfer345Options& opt,
                           Progress& progress) {
  mask.geometry().validate();
  const auto box = bounding_box(mask);
  if (!box) {
    ChamferField empty;
    empty.grid = mask.geometry();
    empty.weights = weights;
    return empty;
  }
  const bool fast = weights.is345();
  check_chamfer_fits(weights, *box);
  const u16 inf = chamfer_unknown(weights);
  std::vector<std::array<int, 2>> spans;
  const bool spans_needed = fast && opt.method == DistanceMethod::two_pass;
  ChamferField f = init_field(mask, *box, inf, spans_needed ? &spans : nullptr);
  f.weights = weights;
  if (opt.method == DistanceMethod::peel)
    peel(f, progress);
  else if (fast)
    two_pass(f, spans, progress);
  else
    two_pass_generic(f, progress);
  progress.update("distance", 1.0);
  return f;
}

DistanceField chamfer345(const Mask& mask, const Chamfer345Options& opt, Progress& progress) {
  return chamfer345_field(mask, opt, progress).to_grid();
}

}  // namespace voxrig
