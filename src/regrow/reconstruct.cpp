#include "voxrig/regrow/reconstruct.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "voxrig/core/error.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

namespace {

// Clamps a real index to [lo, hi] before converting, so huge values cannot overflow an int.
inline int clampi(double v, int lo, int hi) {
  return v <= lo ? lo : (v >= hi ? hi : int(v));
}

struct BallBox {
  int z0, z1;  // inclusive z range in the grid, may be empty
  bool integer;
};

// Fills the part of ball b in slices [za, zb] of out.
void fill_ball(Mask& out, const Ball& b, const BallBox& box, int za, int zb, BallShape shape) {
  const int nx = out.nx(), ny = out.ny();
  const int z0 = std::max(za, box.z0), z1 = std::min(zb, box.z1);
  if (z0 > z1) return;
  const double r = b.radius;
  if (box.integer && shape == BallShape::chamfer345) {
    const int ci = int(std::lround(b.centre.x())), cj = int(std::lround(b.centre.y())), ck = int(std::lround(b.centre.z()));
    const int R = int(std::lround(r));
    const int ext = (R - 1) / 3;  // 3t < R
    for (int k = z0; k <= z1; ++k) {
      const int v = std::abs(k - ck);
      const int j0 = std::max(0, cj - ext), j1 = std::min(ny - 1, cj + ext);
      for (int j = j0; j <= j1; ++j) {
        const int u = std::abs(j - cj);
        const int m = std::max(u, v), s = u + v;
        if (2 * m + s >= R) continue;  // N(0) >= R: row empty
        const int tmax = (3 * m + s < R) ? (R - s - 1) / 3 : R - 2 * m - s - 1;
        const int i0 = std::max(0, ci - tmax), i1 = std::min(nx - 1, ci + tmax);
        if (i0 <= i1) std::memset(&out(i0, j, k), 1, std::size_t(i1 - i0 + 1));
      }
    }
    return;
  }
  const double cx = b.centre.x(), cy = b.centre.y(), cz = b.centre.z();
  const double ext = r / 3;  // for both shapes every voxel of the ball has |offset| < r/3 per axis
  const int j0 = clampi(std::floor(cy - ext), 0, ny - 1), j1 = clampi(std::ceil(cy + ext), 0, ny - 1);
  for (int k = z0; k <= z1; ++k) {
    const double v = std::abs(k - cz);
    for (int j = j0; j <= j1; ++j) {
      const double u = std::abs(j - cy);
      double T;  // half-width: |i - cx| < T
      if (shape == BallShape::chamfer345) {
        const double m = std::max(u, v), s = u + v;
        T = (3 * m + s < r) ? (r - s) / 3 : r - 2 * m - s;
      } else {
        const double q = ext * ext - u * u - v * v;
        T = q > 0 ? std::sqrt(q) : 0;
      }
      if (T <= 0) continue;
      // Integers i with cx - T < i < cx + T.
      const double lo = std::floor(cx - T) + 1, hi = std::ceil(cx + T) - 1;
      if (hi < 0 || lo > nx - 1 || lo > hi) continue;
      const int i0 = clampi(lo, 0, nx - 1), i1 = clampi(hi, 0, nx - 1);
      std::memset(&out(i0, j, k), 1, std::size_t(i1 - i0 + 1));
    }
  }
}

}  // namespace

Mask regrow(const Geometry& grid, std::span<const Ball> balls, const RegrowOptions& opt,
            Progress& progress) {
  grid.validate();
  Mask out(grid, 0);
  const int nz = grid.dims[2];
  std::vector<BallBox> boxes(balls.size());
  for (std::size_t n = 0; n < balls.size(); ++n) {
    const Ball& b = balls[n];
    if (!b.centre.allFinite() || !std::isfinite(b.radius))
      throw InvalidData("ball " + std::to_string(n) + " has a non-finite centre or radius");
    const double ext = b.radius / 3;
    BallBox bb;
    // Centres within 1e-4 voxel of the lattice (exported and re-imported poses) count as
    // integer, so round-off never flips a voxel on a ball's exact boundary.
    auto near_int = [](double v) { return std::abs(v) < 1e6 && std::abs(v - std::round(v)) < 1e-4; };
    bb.integer = near_int(b.centre.x()) && near_int(b.centre.y()) && near_int(b.centre.z()) && near_int(b.radius);
    const Vec3& c = b.centre;
    const bool outside = b.radius <= 0 || c.x() + ext < 0 || c.y() + ext < 0 || c.z() + ext < 0 ||
                         c.x() - ext > grid.dims[0] - 1 || c.y() - ext > grid.dims[1] - 1 ||
                         c.z() - ext > nz - 1;
    if (outside) {
      bb.z0 = 1, bb.z1 = 0;
    } else {
      bb.z0 = clampi(std::floor(c.z() - ext), 0, nz - 1);
      bb.z1 = clampi(std::ceil(c.z() + ext), 0, nz - 1);
    }
    boxes[n] = bb;
  }
  // Order balls by their first slice so each slab scans only the balls that can touch it.
  std::vector<std::size_t> order(balls.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return boxes[a].z0 < boxes[b].z0 || (boxes[a].z0 == boxes[b].z0 && a < b);
  });
  const int slab = 4;
  tbb::parallel_for(tbb::blocked_range<int>(0, (nz + slab - 1) / slab), [&](auto r) {
    progress.check();
    for (int s = r.begin(); s < r.end(); ++s) {
      const int za = s * slab, zb = std::min(nz - 1, za + slab - 1);
      for (std::size_t oi : order) {
        const BallBox& bb = boxes[oi];
        if (bb.z0 > zb) break;
        if (bb.z1 < za) continue;
        fill_ball(out, balls[oi], bb, za, zb, opt.shape);
      }
    }
    progress.update("regrow", double(r.end()) * slab / std::max(1, nz));
  });
  return out;
}

std::vector<Ball> balls_of(const SkeletonTree& tree, bool fill) {
  std::vector<Ball> b;
  b.reserve(tree.nodes.size());
  for (const auto& n : tree.nodes) b.push_back({n.position, n.dt});
  if (!fill) return b;
  for (const auto& n : tree.nodes) {
    if (n.parent < 0) continue;
    const TreeNode& p = tree.nodes[std::size_t(n.parent)];
    const Vec3 rv(n.voxel[0] - p.voxel[0], n.voxel[1] - p.voxel[1], n.voxel[2] - p.voxel[2]);
    const double rest = rv.norm(), now = (n.position - p.position).norm();
    if (rest > 2.0 || now <= rest + 0.25) continue;
    const int k = int(std::ceil(now / 0.5));
    for (int i = 1; i < k; ++i) {
      const double f = double(i) / k;
      b.push_back({p.position + f * (n.position - p.position), p.dt + f * (n.dt - p.dt)});
    }
  }
  return b;
}

Mask reconstruct(const SkeletonTree& tree, const RegrowOptions& opt, Progress& progress) {
  const auto b = balls_of(tree, opt.fill_stretched_edges);
  return regrow(tree.grid, b, opt, progress);
}

Quality compare(const Mask& a, const Mask& b) {
  if (a.dims() != b.dims())
    throw InvalidData("cannot compare grids of different dimensions");
  struct Acc {
    std::size_t a = 0, b = 0, both = 0;
  };
  const std::uint8_t* pa = a.data();
  const std::uint8_t* pb = b.data();
  const Acc acc = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, a.size(), 1 << 18), Acc{},
      [&](auto r, Acc s) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const bool x = pa[i] != 0, y = pb[i] != 0;
          s.a += x, s.b += y, s.both += x && y;
        }
        return s;
      },
      [](Acc x, Acc y) { return Acc{x.a + y.a, x.b + y.b, x.both + y.both}; });
  Quality q;
  q.object = acc.a;
  q.rebuilt = acc.b;
  q.missing = acc.a - acc.both;
  q.extra = acc.b - acc.both;
  q.dice = (acc.a + acc.b) == 0 ? 1.0 : 2.0 * double(acc.both) / double(acc.a + acc.b);
  return q;
}

}  // namespace voxrig
