#include "voxrig/core/block_halo.hpp"

#include <cstring>

namespace voxrig {

std::size_t block_shell_size(const Index3& d) {
  const std::size_t x = std::size_t(d[0]), y = std::size_t(d[1]), z = std::size_t(d[2]);
  return 2 * (y * z + x * z + x * y);
}

Index3 halo_direction(int i) {
  const int k = i < 13 ? i : i + 1;  // the centre (13 in raster order) is left out
  return {k % 3 - 1, (k / 3) % 3 - 1, k / 9 - 1};
}

namespace {

// The value at (x, y, z), a voxel on the boundary of a block of dims d, read from its shell.
template <class T>
T shell_at(const T* s, const Index3& d, int x, int y, int z) {
  const std::size_t X = std::size_t(d[0]), Y = std::size_t(d[1]), Z = std::size_t(d[2]);
  const std::size_t yz = Y * Z, xz = X * Z;
  if (x == 0) return s[std::size_t(z) * Y + std::size_t(y)];
  if (x == d[0] - 1) return s[yz + std::size_t(z) * Y + std::size_t(y)];
  if (y == 0) return s[2 * yz + std::size_t(z) * X + std::size_t(x)];
  if (y == d[1] - 1) return s[2 * yz + xz + std::size_t(z) * X + std::size_t(x)];
  if (z == 0) return s[2 * yz + 2 * xz + std::size_t(y) * X + std::size_t(x)];
  return s[2 * yz + 2 * xz + X * Y + std::size_t(y) * X + std::size_t(x)];
}

}  // namespace

template <class T>
void block_shell(const Index3& d, const T* v, T* s) {
  const std::size_t X = std::size_t(d[0]), Y = std::size_t(d[1]), Z = std::size_t(d[2]);
  auto at = [&](std::size_t x, std::size_t y, std::size_t z) { return v[(z * Y + y) * X + x]; };
  T* o = s;
  for (std::size_t x : {std::size_t(0), X - 1})
    for (std::size_t z = 0; z < Z; ++z)
      for (std::size_t y = 0; y < Y; ++y) *o++ = at(x, y, z);
  for (std::size_t y : {std::size_t(0), Y - 1})
    for (std::size_t z = 0; z < Z; ++z, o += X) std::memcpy(o, &v[(z * Y + y) * X], X * sizeof(T));
  for (std::size_t z : {std::size_t(0), Z - 1}) {
    std::memcpy(o, &v[z * Y * X], X * Y * sizeof(T));
    o += X * Y;
  }
}

template <class T>
void block_with_halo(const Index3& d, const T* v, const std::array<const T*, 26>& shells,
                     const std::array<Index3, 26>& nd, T past_grid, T* out) {
  const int X = d[0], Y = d[1], Z = d[2];
  const std::size_t PX = std::size_t(X) + 2, PY = std::size_t(Y) + 2;
  auto at = [&](int x, int y, int z) -> T& { return out[(std::size_t(z) * PY + std::size_t(y)) * PX + std::size_t(x)]; };
  for (int z = 0; z < Z; ++z)
    for (int y = 0; y < Y; ++y) std::memcpy(&at(1, y + 1, z + 1), &v[(std::size_t(z) * Y + y) * X], std::size_t(X) * sizeof(T));
  // Along an axis of direction c, the halo lies at padded index 0 (c = -1), 1..n (0) or n + 1 (+1);
  // the neighbour's voxel there is its last (c = -1), the same (0) or its first (+1).
  for (int i = 0; i < 26; ++i) {
    const Index3 c = halo_direction(i);
    const Index3& n = nd[std::size_t(i)];
    const T* s = shells[std::size_t(i)];
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = c[a] < 0 ? 0 : c[a] > 0 ? d[a] + 1 : 1;
      hi[a] = c[a] < 0 ? 0 : c[a] > 0 ? d[a] + 1 : d[a];
    }
    auto src = [&](int a, int p) { return c[a] < 0 ? n[a] - 1 : c[a] > 0 ? 0 : p - 1; };
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y)
        for (int x = lo[0]; x <= hi[0]; ++x)
          at(x, y, z) = s ? shell_at(s, n, src(0, x), src(1, y), src(2, z)) : past_grid;
  }
}

template void block_shell<std::uint16_t>(const Index3&, const std::uint16_t*, std::uint16_t*);
template void block_shell<double>(const Index3&, const double*, double*);
template void block_with_halo<std::uint16_t>(const Index3&, const std::uint16_t*, const std::array<const std::uint16_t*, 26>&,
                                             const std::array<Index3, 26>&, std::uint16_t, std::uint16_t*);
template void block_with_halo<double>(const Index3&, const double*, const std::array<const double*, 26>&,
                                      const std::array<Index3, 26>&, double, double*);

}  // namespace voxrig
