#include "voxrig/regrow/reconstruct.hpp"

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>

#include "voxrig/dt/euclidean.hpp"

#include "voxrig/core/error.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

namespace {

// Centres within 1e-4 voxel of the lattice (exported and re-imported poses) count as integer, so
// round-off never flips a voxel on a ball's exact boundary. Euclidean radii are real: only the
// centre decides; chamfer balls need an integer radius too.
bool near_int(double v) { return std::abs(v) < 1e6 && std::abs(v - std::round(v)) < 1e-4; }
bool on_lattice(const Ball& b, const Metric& m) {
  return near_int(b.centre.x()) && near_int(b.centre.y()) && near_int(b.centre.z()) &&
         (m.kind == MetricKind::euclidean || near_int(b.radius));
}

// Clamps a real index to [lo, hi] before converting, so huge values cannot overflow an int.
inline int clampi(double v, int lo, int hi) {
  return v <= lo ? lo : (v >= hi ? hi : int(v));
}

struct BallBox {
  int z0, z1;  // inclusive z range in the grid, may be empty
  bool integer;
};

// What the fill of one metric needs, prepared once per regrowth.
struct BallKit {
  Metric metric;
  BallShape shape;
  bool native345 = true;               // <3,4,5> closed forms
  std::optional<ChamferNorm> norm;     // other chamfer masks, real centres
  ChamferDistanceTable table;          // other chamfer masks, integer centres
  SquaredSpacing s2{1, 1, 1};          // euclidean
  std::array<double, 3> ext_per_unit{1.0 / 3, 1.0 / 3, 1.0 / 3};  // half-extent per radius unit
};

// Integers i with c - T < i < c + T, clipped to [0, n-1]; false when empty.
inline bool span(double c, double T, int n, int& i0, int& i1) {
  if (T <= 0) return false;
  const double lo = std::floor(c - T) + 1, hi = std::ceil(c + T) - 1;
  if (hi < 0 || lo > n - 1 || lo > hi) return false;
  i0 = clampi(lo, 0, n - 1), i1 = clampi(hi, 0, n - 1);
  return true;
}

// Per-voxel fill for the metrics without a closed-form span: `inside(dx, dy, dz)` with offsets
// from the centre.
template <class Inside>
void fill_box(Mask& out, const Ball& b, const BallKit& kit, int z0, int z1, const Inside& inside) {
  const int nx = out.nx(), ny = out.ny();
  const double ex = b.radius * kit.ext_per_unit[0], ey = b.radius * kit.ext_per_unit[1];
  const int i0 = clampi(std::floor(b.centre.x() - ex), 0, nx - 1), i1 = clampi(std::ceil(b.centre.x() + ex), 0, nx - 1);
  const int j0 = clampi(std::floor(b.centre.y() - ey), 0, ny - 1), j1 = clampi(std::ceil(b.centre.y() + ey), 0, ny - 1);
  for (int k = z0; k <= z1; ++k)
    for (int j = j0; j <= j1; ++j) {
      std::uint8_t* row = &out(0, j, k);
      for (int i = i0; i <= i1; ++i)
        if (!row[i] && inside(i - b.centre.x(), j - b.centre.y(), k - b.centre.z())) row[i] = 1;
    }
}

void fill_euclidean(Mask& out, const Ball& b, const BallBox& box, const BallKit& kit, int z0, int z1) {
  const int nx = out.nx(), ny = out.ny();
  const auto& s2 = kit.s2;
  const double r = b.radius, r2 = r * r;
  const double ey = r * kit.ext_per_unit[1];
  if (box.integer) {
    // Exactly the EDT's expression: squared_distance(offset) < r*r.
    const long ci = std::lround(b.centre.x()), cj = std::lround(b.centre.y()), ck = std::lround(b.centre.z());
    const int j0 = clampi(double(cj) - std::ceil(ey), 0, ny - 1), j1 = clampi(double(cj) + std::ceil(ey), 0, ny - 1);
    for (int k = z0; k <= z1; ++k)
      for (int j = j0; j <= j1; ++j) {
        if (!(squared_distance(s2, 0, j - cj, k - ck) < r2)) continue;
        // Widest t with squared_distance(t, ..) < r2: estimate, then settle by the exact test.
        const double rest = r2 - (s2[1] * double((j - cj) * (j - cj)) + s2[2] * double((k - ck) * (k - ck)));
        long t = rest > 0 ? long(std::sqrt(rest / s2[0])) : 0;
        while (t > 0 && !(squared_distance(s2, t, j - cj, k - ck) < r2)) --t;
        while (squared_distance(s2, t + 1, j - cj, k - ck) < r2) ++t;
        const long lo = std::max(0L, ci - t), hi = std::min(long(nx - 1), ci + t);
        if (lo <= hi) std::memset(&out(int(lo), j, k), 1, std::size_t(hi - lo + 1));
      }
    return;
  }
  const double cx = b.centre.x(), cy = b.centre.y(), cz = b.centre.z();
  const int j0 = clampi(std::floor(cy - ey), 0, ny - 1), j1 = clampi(std::ceil(cy + ey), 0, ny - 1);
  // The span's ends are settled by the integer path's very test, summed in its order, so a voxel
  // on the sphere is outside however the square root rounds (and a preview's half-integer centre,
  // whose terms are the fine ones scaled by powers of two, decides as the fine grid does).
  auto inside = [&](int i, int j, int k) {
    const double dx = i - cx, dy = j - cy, dz = k - cz;
    return (s2[0] * (dx * dx) + s2[1] * (dy * dy)) + s2[2] * (dz * dz) < r2;
  };
  for (int k = z0; k <= z1; ++k)
    for (int j = j0; j <= j1; ++j) {
      const double q = r2 - s2[1] * (j - cy) * (j - cy) - s2[2] * (k - cz) * (k - cz);
      int i0, i1;
      if (!(q > 0) || !span(cx, std::sqrt(q / s2[0]), nx, i0, i1)) continue;
      while (i0 <= i1 && !inside(i0, j, k)) ++i0;
      while (i1 >= i0 && !inside(i1, j, k)) --i1;
      if (i0 > i1) continue;
      while (i0 > 0 && inside(i0 - 1, j, k)) --i0;
      while (i1 < nx - 1 && inside(i1 + 1, j, k)) ++i1;
      std::memset(&out(i0, j, k), 1, std::size_t(i1 - i0 + 1));
    }
}

// Fills the part of ball b in slices [za, zb] of out.
void fill_ball(Mask& out, const Ball& b, const BallBox& box, int za, int zb, const BallKit& kit) {
  const int nx = out.nx(), ny = out.ny();
  const int z0 = std::max(za, box.z0), z1 = std::min(zb, box.z1);
  if (z0 > z1) return;
  const double r = b.radius;
  const BallShape shape = kit.shape;
  if (kit.metric.kind == MetricKind::euclidean) return fill_euclidean(out, b, box, kit, z0, z1);
  if (!kit.native345 && shape == BallShape::chamfer345) {
    if (box.integer) {
      // Exact path costs; along a row the cost grows with |dx|, so each row is one span.
      const int R = int(std::lround(r));
      const Index3& e = kit.table.extent();
      const int ci = int(std::lround(b.centre.x())), cj = int(std::lround(b.centre.y())), ck = int(std::lround(b.centre.z()));
      const int ey = std::min(e[1], (R - 1) / std::max(1, kit.metric.weights(0, 1, 0)));
      for (int k = z0; k <= z1; ++k) {
        const int dz = k - ck;
        if (std::abs(dz) > e[2]) continue;
        for (int j = std::max(0, cj - ey); j <= std::min(ny - 1, cj + ey); ++j) {
          const int dy = j - cj;
          if (kit.table(0, dy, dz) >= R) continue;
          int t = 0;
          while (t < e[0] && kit.table(t + 1, dy, dz) < R) ++t;
          const int i0 = std::max(0, ci - t), i1 = std::min(nx - 1, ci + t);
          if (i0 <= i1) std::memset(&out(i0, j, k), 1, std::size_t(i1 - i0 + 1));
        }
      }
      return;
    }
    return fill_box(out, b, kit, z0, z1, [&](double dx, double dy, double dz) { return (*kit.norm)(dx, dy, dz) < r; });
  }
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
      int i0, i1;
      if (span(cx, T, nx, i0, i1)) std::memset(&out(i0, j, k), 1, std::size_t(i1 - i0 + 1));
    }
  }
}

}  // namespace

Mask regrow(const Geometry& grid, std::span<const Ball> balls, const RegrowOptions& opt,
            Progress& progress) {
  grid.validate();
  Mask out(grid, 0);
  const int nz = grid.dims[2];
  BallKit kit;
  kit.metric = opt.metric;
  kit.shape = opt.shape;
  double rmax = 0;
  for (const Ball& b : balls)
    if (std::isfinite(b.radius)) rmax = std::max(rmax, b.radius);
  if (opt.metric.kind == MetricKind::euclidean) {
    kit.native345 = false;
    kit.s2 = squared_spacing(grid.spacing);
    for (int a = 0; a < 3; ++a) kit.ext_per_unit[std::size_t(a)] = 1.0 / grid.spacing[std::size_t(a)];
  } else if (!opt.metric.weights.is345()) {
    kit.native345 = false;
    const ChamferWeights& w = opt.metric.weights;
    for (int a = 0; a < 3; ++a) kit.ext_per_unit[std::size_t(a)] = 1.0 / w(a == 0, a == 1, a == 2);
    if (opt.shape == BallShape::chamfer345) {
      kit.norm.emplace(w);
      const Index3 e{int(std::min(rmax, 1e6) / w(1, 0, 0)) + 1, int(std::min(rmax, 1e6) / w(0, 1, 0)) + 1,
                     int(std::min(rmax, 1e6) / w(0, 0, 1)) + 1};
      if (double(e[0] + 1) * (e[1] + 1) * (e[2] + 1) > double(1 << 27))
        throw InvalidData("a ball radius of " + std::to_string(rmax) + " chamfer units is too large for this mask");
      kit.table = ChamferDistanceTable(w, e);
    } else {
      // Euclidean balls of radius r chamfer units: |S(q - c)| < r * min(spacing) / 3 mm.
      kit.metric = Metric::for_grid(MetricKind::euclidean, grid);
      kit.s2 = squared_spacing(grid.spacing);
      const double unit = opt.metric.unit_mm(grid);
      for (int a = 0; a < 3; ++a) kit.s2[std::size_t(a)] /= unit * unit;
      for (int a = 0; a < 3; ++a) kit.ext_per_unit[std::size_t(a)] = unit / grid.spacing[std::size_t(a)];
    }
  }
  std::vector<BallBox> boxes(balls.size());
  for (std::size_t n = 0; n < balls.size(); ++n) {
    const Ball& b = balls[n];
    if (!b.centre.allFinite() || !std::isfinite(b.radius))
      throw InvalidData("ball " + std::to_string(n) + " has a non-finite centre or radius");
    const double ext = b.radius * std::max({kit.ext_per_unit[0], kit.ext_per_unit[1], kit.ext_per_unit[2]});
    BallBox bb;
    bb.integer = on_lattice(b, kit.metric);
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
        fill_ball(out, balls[oi], bb, za, zb, kit);
      }
    }
    progress.update("regrow", double(r.end()) * slab / std::max(1, nz));
  });
  return out;
}

BallTest::BallTest(const Metric& m, const Geometry& grid) : metric_(m) {
  if (m.kind == MetricKind::euclidean) {
    s2_ = squared_spacing(grid.spacing);
  } else if (!m.weights.is345()) {
    norm_ = std::make_shared<ChamferNorm>(m.weights);
  }
}

bool BallTest::contains(const Ball& b, const Index3& q) const {
  constexpr double margin = 1e-6;  // a voxel on the boundary counts as outside: never a false "in"
  const double dx = q[0] - b.centre.x(), dy = q[1] - b.centre.y(), dz = q[2] - b.centre.z();
  if (metric_.kind == MetricKind::euclidean)
    return s2_[0] * dx * dx + s2_[1] * dy * dy + s2_[2] * dz * dz < b.radius * b.radius - margin;
  if (norm_) return (*norm_)(dx, dy, dz) < b.radius - margin;
  double a = std::abs(dx), c = std::abs(dy), e = std::abs(dz);  // N345 = 3 max + mid + min
  if (a < c) std::swap(a, c);
  if (a < e) std::swap(a, e);
  return 3 * a + c + e < b.radius - margin;
}

void add_edge_fill(const BallTest& test, const Geometry& grid, const Ball& a, const Ball& b, std::vector<Ball>& out) {
  const Vec3 d = b.centre - a.centre;
  const double longest = d.cwiseAbs().maxCoeff();
  if (!std::isfinite(longest)) return;
  const double cap = 4.0 * (grid.dims[0] + grid.dims[1] + grid.dims[2]);  // a limb posed far off the grid
  const int steps = int(std::ceil(std::min(longest, cap) / 0.5));
  const double floor_r = test.metric().kind == MetricKind::euclidean ? 1e-3 : 1.0;  // holds its own voxel
  // The voxels nearest the samples (every half voxel, so consecutive ones touch) that the two
  // balls hold must follow each other 26-adjacently; where they do not, the samples between get
  // balls of their own.
  struct Pending {
    Index3 q;
    double f;
  };
  std::vector<Pending> pending;
  std::optional<Index3> prev;
  auto adjacent = [](const Index3& u, const Index3& v) {
    return std::abs(u[0] - v[0]) <= 1 && std::abs(u[1] - v[1]) <= 1 && std::abs(u[2] - v[2]) <= 1;
  };
  auto flush = [&] {
    for (const Pending& p : pending)
      out.push_back({Vec3(p.q[0], p.q[1], p.q[2]), std::max(floor_r, a.radius + p.f * (b.radius - a.radius))});
    pending.clear();
  };
  for (int s = 0; s <= steps; ++s) {
    const double f = steps == 0 ? 0.0 : double(s) / steps;
    const Vec3 p = a.centre + f * d;
    const Index3 q{int(std::lround(p.x())), int(std::lround(p.y())), int(std::lround(p.z()))};
    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= grid.dims[0] || q[1] >= grid.dims[1] || q[2] >= grid.dims[2]) continue;
    if (!pending.empty() && pending.back().q == q) continue;
    if (test.contains(a, q) || test.contains(b, q)) {
      if (!pending.empty() && (!prev || !adjacent(*prev, q))) flush();
      pending.clear();
      prev = q;
    } else {
      pending.push_back({q, f});
    }
  }
  if (!pending.empty()) flush();  // the far centre's own voxel is in neither ball
}

std::vector<Ball> balls_of(const SkeletonTree& tree, bool fill) {
  std::vector<Ball> b;
  b.reserve(tree.nodes.size());
  for (const auto& n : tree.nodes) b.push_back({n.position, n.dt});
  if (tree.rig) {
    // A rig regrows in one piece: every edge but the cuts is covered, voxel by voxel along the
    // segment between its two centres, by its two balls or by small balls added on the gaps.
    std::vector<char> cut(tree.nodes.size(), 0);
    for (int c : tree.rig->cuts) cut[std::size_t(c)] = 1;
    const BallTest test(tree.metric, tree.grid);
    const std::size_t n_nodes = tree.nodes.size();
    for (std::size_t i = 0; i < n_nodes; ++i) {
      const int p = tree.nodes[i].parent;
      if (p < 0 || cut[i]) continue;
      const Ball pa = b[std::size_t(p)], pb = b[i];  // copies: the vector grows
      add_edge_fill(test, tree.grid, pa, pb, b);
    }
  }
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

Geometry coarse_geometry(const Geometry& grid, int level) {
  if (level < 1 || level > 64) throw InvalidArgument("a preview level must be 1 to 64, not " + std::to_string(level));
  Geometry g = grid;
  for (std::size_t a = 0; a < 3; ++a) {
    g.dims[a] = (grid.dims[a] + level - 1) / level;
    g.spacing[a] = grid.spacing[a] * level;
  }
  return g;
}

double coarse_radius_scale(const Metric& metric, int level) {
  return metric.kind == MetricKind::euclidean ? 1.0 : 1.0 / level;
}

Mask reconstruct(const SkeletonTree& tree, const RegrowOptions& opt, Progress& progress) {
  auto b = balls_of(tree, opt.fill_stretched_edges);
  RegrowOptions o = opt;
  o.metric = tree.metric;
  if (opt.level == 1) return regrow(tree.grid, b, o, progress);
  // A ball N(q - c) < r at fine voxel q = L i is N(i - c / L) < r / L on the coarse grid (norms
  // are homogeneous); a Euclidean radius is in mm, which the coarse spacing already scales.
  const Geometry coarse = coarse_geometry(tree.grid, opt.level);
  const double s = 1.0 / opt.level, rs = coarse_radius_scale(tree.metric, opt.level);
  for (Ball& ball : b) {
    if (on_lattice(ball, tree.metric)) {  // as the full regrowth tests it: on the lattice exactly
      ball.centre = ball.centre.array().round();
      if (tree.metric.kind != MetricKind::euclidean) ball.radius = std::round(ball.radius);
    }
    ball.centre *= s;
    ball.radius *= rs;
  }
  return regrow(coarse, b, o, progress);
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
