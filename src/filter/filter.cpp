#include "voxrig/filter/filter.hpp"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace voxrig {

Grid<float> gaussian_blur(const Grid<float>& in, double sigma) {
  const int r = int(std::ceil(2.5 * sigma));
  std::vector<float> w(std::size_t(2 * r + 1));
  float sum = 0;
  for (int i = -r; i <= r; ++i) sum += w[std::size_t(i + r)] = float(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (auto& x : w) x /= sum;
  Grid<float> a = in, b(in.geometry(), 0.0f);
  const Index3 n = in.dims();
  const std::ptrdiff_t stride[3] = {1, n[0], std::ptrdiff_t(n[0]) * n[1]};
  for (int axis = 0; axis < 3; ++axis) {
    tbb::parallel_for(0, n[2], [&](int k) {
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          const int c[3] = {i, j, k};
          float acc = 0;
          const std::size_t base = a.index(i, j, k);
          for (int t = -r; t <= r; ++t) {
            const int q = c[axis] + t;
            if (q < 0 || q >= n[axis]) continue;
            acc += w[std::size_t(t + r)] * a.data()[std::ptrdiff_t(base) + std::ptrdiff_t(t) * stride[axis]];
          }
          b(i, j, k) = acc;
        }
    });
    std::swap(a, b);
  }
  return a;
}

std::size_t boundary_faces(const Mask& m) {
  std::size_t f = 0;
  for (int k = 0; k < m.nz(); ++k)
    for (int j = 0; j < m.ny(); ++j)
      for (int i = 0; i < m.nx(); ++i) {
        if (!m(i, j, k)) continue;
        f += !m.at_or(i - 1, j, k) + !m.at_or(i + 1, j, k) + !m.at_or(i, j - 1, k) + !m.at_or(i, j + 1, k) +
             !m.at_or(i, j, k - 1) + !m.at_or(i, j, k + 1);
      }
  return f;
}

double roughness(const Mask& m, double sigma) {
  Grid<float> f(m.geometry(), 0.0f);
  for (std::size_t i = 0; i < m.size(); ++i) f.values()[i] = m.values()[i] ? 1.0f : 0.0f;
  const Grid<float> s = gaussian_blur(f, sigma);
  std::size_t flips = 0;
  for (std::size_t i = 0; i < m.size(); ++i) flips += (s.values()[i] >= 0.5f) != (m.values()[i] != 0);
  const std::size_t faces = boundary_faces(m);
  return faces ? double(flips) / double(faces) : 0.0;
}

std::size_t fill_cavities(Mask& m, std::size_t max_voxels) {
  if (max_voxels == 0) return 0;
  const int nx = m.nx(), ny = m.ny(), nz = m.nz();
  const std::size_t sy = std::size_t(nx), sz = sy * std::size_t(ny), n = sz * std::size_t(nz);
  std::uint8_t* v = m.data();
  for (std::size_t i = 0; i < n; ++i) v[i] = v[i] != 0;
  // 0 background not yet seen, 1 object, 2 background known to be open or large, 3 in this flood.
  constexpr std::uint8_t kOpen = 2, kFlood = 3;
  std::vector<std::size_t> flood;
  std::size_t filled = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (v[s] != 0) continue;
    flood.assign(1, s);
    v[s] = kFlood;
    bool open = false;
    for (std::size_t q = 0; q < flood.size() && !open; ++q) {
      const std::size_t i = flood[q];
      const int x = int(i % sy), y = int(i / sy % std::size_t(ny)), z = int(i / sz);
      if (x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1) {
        open = true;  // reaches a face: outside
        break;
      }
      for (const std::size_t j : {i - 1, i + 1, i - sy, i + sy, i - sz, i + sz}) {
        if (v[j] == kOpen) open = true;
        if (v[j] != 0) continue;
        v[j] = kFlood;
        flood.push_back(j);
      }
      if (flood.size() > max_voxels) open = true;
    }
    const std::uint8_t to = open ? kOpen : 1;
    for (const std::size_t i : flood) v[i] = to;
    if (!open) filled += flood.size();
  }
  for (std::size_t i = 0; i < n; ++i)
    if (v[i] == kOpen) v[i] = 0;
  return filled;
}

Mask majority_filter(const Mask& m) {
  const Index3 n = m.dims();
  const std::size_t sy = std::size_t(n[0]), sz = sy * std::size_t(n[1]);
  // Box sums of 3 along x, then y, then z (counts up to 27 fit a byte); outside counts 0.
  std::vector<std::uint8_t> a(m.size()), b(m.size());
  tbb::parallel_for(0, n[2], [&](int k) {
    for (int j = 0; j < n[1]; ++j) {
      const std::size_t row = std::size_t(k) * sz + std::size_t(j) * sy;
      for (int i = 0; i < n[0]; ++i) {
        int c = m.values()[row + std::size_t(i)] != 0;
        if (i > 0) c += m.values()[row + std::size_t(i) - 1] != 0;
        if (i + 1 < n[0]) c += m.values()[row + std::size_t(i) + 1] != 0;
        a[row + std::size_t(i)] = std::uint8_t(c);
      }
    }
  });
  auto pass = [&](const std::vector<std::uint8_t>& from, std::vector<std::uint8_t>& to, int axis) {
    const std::size_t step = axis == 1 ? sy : sz;
    const int len = n[axis];
    tbb::parallel_for(0, n[2], [&](int k) {
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i) {
          const std::size_t at = std::size_t(k) * sz + std::size_t(j) * sy + std::size_t(i);
          const int c = axis == 1 ? j : k;
          int s = from[at];
          if (c > 0) s += from[at - step];
          if (c + 1 < len) s += from[at + step];
          to[at] = std::uint8_t(s);
        }
    });
  };
  pass(a, b, 1);
  pass(b, a, 2);
  Mask out(m.geometry(), 0);
  for (std::size_t i = 0; i < m.size(); ++i) out.values()[i] = a[i] >= 14;
  return out;
}

}  // namespace voxrig
