#include "voxrig/dt/chamfer345.hpp"

#include <algorithm>
#include <cstring>

#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"

namespace voxrig {

namespace {

using u16 = std::uint16_t;
constexpr u16 kInf = 65535 - 5;  // + any weight still fits in 16 bits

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

inline void scan_forward(u16* cur, int X) {
  u16 prev = cur[0];
  for (int x = 1; x < X - 1; ++x) {
    const u16 v = mn(cur[x], u16(prev + 3));
    cur[x] = v;
    prev = v;
  }
}

inline void scan_backward(u16* cur, int X) {
  u16 prev = cur[X - 1];
  for (int x = X - 2; x >= 1; --x) {
    const u16 v = mn(cur[x], u16(prev + 3));
    cur[x] = v;
    prev = v;
  }
}

// The box stored: bounding box of the object grown by one voxel; the outer layer stays 0.
ChamferField init_field(const Mask& mask, const Box3& b) {
  ChamferField f;
  f.grid = mask.geometry();
  f.offset = {b.lo[0] - 1, b.lo[1] - 1, b.lo[2] - 1};
  f.dims = {b.hi[0] - b.lo[0] + 3, b.hi[1] - b.lo[1] + 3, b.hi[2] - b.lo[2] + 3};
  f.d.assign(std::size_t(f.dims[0]) * f.dims[1] * f.dims[2], 0);
  const int w = b.hi[0] - b.lo[0] + 1;
  for (int k = b.lo[2]; k <= b.hi[2]; ++k)
    for (int j = b.lo[1]; j <= b.hi[1]; ++j) {
      const std::uint8_t* src = &mask(b.lo[0], j, k);
      u16* dst = &f.d[f.index(1, j - f.offset[1], k - f.offset[2])];
      for (int i = 0; i < w; ++i) dst[i] = src[i] ? kInf : 0;
    }
  return f;
}

void two_pass(ChamferField& f, Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  u16* d = f.d.data();
  auto row = [&](int y, int z) { return d + (std::size_t(z) * Y + y) * X; };
  for (int z = 1; z < Z - 1; ++z) {
    for (int y = 1; y < Y - 1; ++y) {
      u16* cur = row(y, z);
      row_pass(cur, row(y - 1, z - 1), row(y, z - 1), row(y + 1, z - 1), row(y - 1, z), X);
      scan_forward(cur, X);
    }
    if ((z & 15) == 0) {
      progress.check();
      progress.update("distance", 0.5 * z / Z);
    }
  }
  for (int z = Z - 2; z >= 1; --z) {
    for (int y = Y - 2; y >= 1; --y) {
      u16* cur = row(y, z);
      row_pass(cur, row(y + 1, z + 1), row(y, z + 1), row(y - 1, z + 1), row(y + 1, z), X);
      scan_backward(cur, X);
    }
    if ((z & 15) == 0) {
      progress.check();
      progress.update("distance", 0.5 + 0.5 * (Z - z) / Z);
    }
  }
}

void peel(ChamferField& f, Progress& progress) {
  const int X = f.dims[0], Y = f.dims[1], Z = f.dims[2];
  u16* d = f.d.data();
  std::ptrdiff_t off[26];
  u16 w[26];
  int n = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int l1 = std::abs(dx) + std::abs(dy) + std::abs(dz);
        if (l1 == 0) continue;
        off[n] = dx + std::ptrdiff_t(X) * (dy + std::ptrdiff_t(Y) * dz);
        w[n] = u16(2 + l1);  // face 3, edge 4, vertex 5
        ++n;
      }
  // Pass 1: boundary voxels get 3/4/5 from their nearest kind of background neighbour.
  std::vector<std::size_t> front, next;
  for (int z = 1; z < Z - 1; ++z)
    for (int y = 1; y < Y - 1; ++y)
      for (int x = 1; x < X - 1; ++x) {
        const std::size_t p = x + std::size_t(X) * (y + std::size_t(Y) * z);
        if (d[p] == 0) continue;
        u16 best = kInf;
        for (int q = 0; q < 26; ++q)
          if (d[p + off[q]] == 0) best = mn(best, w[q]);
        if (best != kInf) {
          d[p] = best;
          front.push_back(p);
        }
      }
  // Pass 2: propagate the boundary inwards until no value changes.
  std::vector<std::uint8_t> queued(f.d.size(), 0);
  std::size_t rounds = 0;
  while (!front.empty()) {
    next.clear();
    for (std::size_t p : front) {
      const u16 dp = d[p];
      for (int q = 0; q < 26; ++q) {
        const std::size_t r = p + off[q];
        const u16 cand = u16(dp + w[q]);
        if (d[r] > cand) {  // background (0) never changes
          d[r] = cand;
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

}  // namespace

std::uint16_t ChamferField::at(int i, int j, int k) const {
  i -= offset[0], j -= offset[1], k -= offset[2];
  if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) return 0;
  return d[index(i, j, k)];
}

DistanceField ChamferField::to_grid() const {
  DistanceField out(grid, 0);
  if (d.empty()) return out;
  for (int k = 1; k < dims[2] - 1; ++k)
    for (int j = 1; j < dims[1] - 1; ++j) {
      const u16* src = &d[index(1, j, k)];
      std::memcpy(&out(offset[0] + 1, offset[1] + j, offset[2] + k), src,
                  sizeof(u16) * std::size_t(dims[0] - 2));
    }
  return out;
}

ChamferField chamfer345_field(const Mask& mask, const Chamfer345Options& opt, Progress& progress) {
  mask.geometry().validate();
  const auto box = bounding_box(mask);
  if (!box) {
    ChamferField empty;
    empty.grid = mask.geometry();
    return empty;
  }
  ChamferField f = init_field(mask, *box);
  if (opt.method == DistanceMethod::two_pass)
    two_pass(f, progress);
  else
    peel(f, progress);
  progress.update("distance", 1.0);
  return f;
}

DistanceField chamfer345(const Mask& mask, const Chamfer345Options& opt, Progress& progress) {
  return chamfer345_field(mask, opt, progress).to_grid();
}

}  // namespace voxrig
