#pragma once
// Trilinear interpolation of a float grid at a real index-space point, 0 outside the grid
// (the renderers' shared sampler; private to src/render).
#include <cmath>
#include <cstddef>

#include "voxrig/core/grid.hpp"

namespace voxrig {

inline float trilinear(const Grid<float>& g, const Vec3& p) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const int x0 = int(fx), y0 = int(fy), z0 = int(fz);
  const float ax = float(p.x() - fx), ay = float(p.y() - fy), az = float(p.z() - fz);
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  auto v = [&](int x, int y, int z) -> float {
    return (x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz) ? 0.0f : g(x, y, z);
  };
  if (x0 >= 0 && y0 >= 0 && z0 >= 0 && x0 + 1 < nx && y0 + 1 < ny && z0 + 1 < nz) {
    const float* b = &g(x0, y0, z0);
    const std::size_t sy = std::size_t(nx), sz = std::size_t(nx) * std::size_t(ny);
    const float c00 = b[0] + (b[1] - b[0]) * ax, c10 = b[sy] + (b[sy + 1] - b[sy]) * ax;
    const float c01 = b[sz] + (b[sz + 1] - b[sz]) * ax, c11 = b[sz + sy] + (b[sz + sy + 1] - b[sz + sy]) * ax;
    const float c0 = c00 + (c10 - c00) * ay, c1 = c01 + (c11 - c01) * ay;
    return c0 + (c1 - c0) * az;
  }
  const float c00 = v(x0, y0, z0) + (v(x0 + 1, y0, z0) - v(x0, y0, z0)) * ax;
  const float c10 = v(x0, y0 + 1, z0) + (v(x0 + 1, y0 + 1, z0) - v(x0, y0 + 1, z0)) * ax;
  const float c01 = v(x0, y0, z0 + 1) + (v(x0 + 1, y0, z0 + 1) - v(x0, y0, z0 + 1)) * ax;
  const float c11 = v(x0, y0 + 1, z0 + 1) + (v(x0 + 1, y0 + 1, z0 + 1) - v(x0, y0 + 1, z0 + 1)) * ax;
  const float c0 = c00 + (c10 - c00) * ay, c1 = c01 + (c11 - c01) * ay;
  return c0 + (c1 - c0) * az;
}

}  // namespace voxrig
