#include "voxrig/regrow/grey.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <type_traits>

#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

namespace {

template <class T>
T saturate(double v) {
  if constexpr (std::is_integral_v<T>) {
    if (!std::isfinite(v)) return T(0);
    v = std::round(v);
    if (v <= double(std::numeric_limits<T>::min())) return std::numeric_limits<T>::min();
    if (v >= double(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
    return T(v);
  } else {
    return T(v);
  }
}

// The walk both samplers share: `at(p)` looks at the object corners of the cell around p (the
// clamped position, as corners(p, f) hands them over) and answers, or nullopt when it found no
// object corner; then the sample steps towards `centre` (a voxel of the object), half a voxel at
// a time, until it meets one. After 64 steps, or at the centre, the centre's value.
template <class T, class At, class R = typename std::invoke_result_t<At&, const Vec3&>::value_type>
R sample_towards(const Grid<T>& g, Vec3 p, const Vec3& centre, At&& at) {
  for (int attempt = 0; attempt < 64; ++attempt) {
    if (const auto v = at(p)) return *v;
    const Vec3 d = centre - p;
    const double len = d.norm();
    if (len < 1e-9) break;
    p += d * std::min(1.0, 0.5 / len);
  }
  return R(g(int(centre.x()), int(centre.y()), int(centre.z())));
}

// Calls f(x, y, z, w) for each of the 8 corners of the cell around p (clamped to the grid) that
// lies in the grid and in `object`, w its trilinear weight (0 included).
template <class F>
void object_corners(const Mask& object, const Vec3& p, F&& f) {
  const int n[3] = {object.nx(), object.ny(), object.nz()};
  int i0[3];
  double fr[3];
  for (int a = 0; a < 3; ++a) {
    const double c = std::clamp(p[a], 0.0, double(n[a] - 1));
    i0[a] = int(std::floor(c));
    fr[a] = c - i0[a];
  }
  for (int dz = 0; dz <= 1; ++dz)
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) {
        const double w = (dx ? fr[0] : 1 - fr[0]) * (dy ? fr[1] : 1 - fr[1]) * (dz ? fr[2] : 1 - fr[2]);
        const int x = i0[0] + dx, y = i0[1] + dy, z = i0[2] + dz;
        if (x >= n[0] || y >= n[1] || z >= n[2] || !object(x, y, z)) continue;
        f(x, y, z, w);
      }
}

// Trilinear over the rest object's voxels only, so background never blurs into the object: the
// weights of the corners outside `object` are dropped and the rest renormalised.
template <class T>
double sample_object(const Grid<T>& g, const Mask& object, const Vec3& p, const Vec3& centre) {
  return sample_towards(g, p, centre, [&](const Vec3& q) -> std::optional<double> {
    double sum = 0, wsum = 0;
    object_corners(object, q, [&](int x, int y, int z, double w) {
      if (w == 0) return;
      sum += w * double(g(x, y, z));
      wsum += w;
    });
    if (!(wsum > 0)) return std::nullopt;
    return wsum == 1 ? sum : sum / wsum;
  });
}

// Labels: the value of the object voxel among the 8 corners with the largest trilinear weight (the
// nearest one in each axis when it is an object voxel; ties to the first in z, y, x order), never
// a blend.
template <class T>
T sample_label(const Grid<T>& g, const Mask& object, const Vec3& p, const Vec3& centre) {
  return sample_towards(g, p, centre, [&](const Vec3& q) -> std::optional<T> {
    double best = -1;
    T value{};
    object_corners(object, q, [&](int x, int y, int z, double w) {
      if (w > best) best = w, value = g(x, y, z);
    });
    if (best < 0) return std::nullopt;
    return value;
  });
}

// The metric's real-valued distance, in radius units, of an index-space offset.
struct Norm {
  enum class Kind { n345, polyhedral, euclid } kind = Kind::n345;
  std::optional<ChamferNorm> poly;
  SquaredSpacing s2{1, 1, 1};  // euclid: squared length of an index step in radius units
  Norm(const Metric& m, BallShape shape, const Geometry& g) {
    if (m.kind == MetricKind::euclidean) {
      kind = Kind::euclid;
      s2 = squared_spacing(g.spacing);
    } else if (shape == BallShape::euclidean) {
      kind = Kind::euclid;  // |q - c| < r/3 in index units (or r chamfer units of min(spacing)/3 mm)
      const bool iso = m.weights.is345();
      const double unit = iso ? 1.0 / 3 : m.unit_mm(g);
      s2 = iso ? SquaredSpacing{1, 1, 1} : squared_spacing(g.spacing);
      for (auto& v : s2) v /= unit * unit;
    } else if (!m.weights.is345()) {
      kind = Kind::polyhedral;
      poly.emplace(m.weights);
    }
  }
  double operator()(double dx, double dy, double dz) const {
    switch (kind) {
      case Kind::n345: return n345(dx, dy, dz);
      case Kind::polyhedral: return (*poly)(dx, dy, dz);
      case Kind::euclid: return std::sqrt(s2[0] * dx * dx + s2[1] * dy * dy + s2[2] * dz * dz);
    }
    return 0;
  }
  // Half-width along x of the ball N(d) < r on the row at offsets (dy, dz), an upper bound (a
  // tiny relative slack for round-off); negative when the row misses the ball.
  double row_half_width(double r, double dy, double dz) const {
    const double u = std::abs(dy), v = std::abs(dz), slack = 1e-9 * (1 + std::abs(r));
    switch (kind) {
      case Kind::n345: {  // N345(t, u, v) = 3 max + mid + min: with m = max(u, v), s = u + v
        const double m = std::max(u, v), s = u + v;
        if (2 * m + s >= r + slack) return -1;
        return 3 * m + s < r ? (r - s) / 3 : r - 2 * m - s;
      }
      case Kind::euclid: {
        const double q = r * r - s2[1] * u * u - s2[2] * v * v;
        if (q < -slack * (1 + r)) return -1;
        return std::sqrt(std::max(0.0, q) / s2[0]);
      }
      case Kind::polyhedral: break;
    }
    return std::numeric_limits<double>::infinity();
  }
  // Half-extent per axis of a ball of radius r, in voxels (a safe bound).
  Vec3 extent(double r, const Metric& m) const {
    if (kind == Kind::euclid) return Vec3(r / std::sqrt(s2[0]), r / std::sqrt(s2[1]), r / std::sqrt(s2[2]));
    if (kind == Kind::polyhedral)
      return Vec3(r / m.weights(1, 0, 0), r / m.weights(0, 1, 0), r / m.weights(0, 0, 1));
    return Vec3::Constant(r / 3);
  }
};

// Index-space linear part of a node's rotation: L^-1 R L, L = direction * diag(spacing).
struct NodeMaps {
  std::vector<Eigen::Matrix3d> fwd, inv;
  std::vector<char> identity;
  NodeMaps(const SkeletonTree& t) {
    const Geometry& g = t.grid;
    Eigen::Matrix3d D;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) D(r, c) = g.direction[std::size_t(3 * r + c)];
    const Eigen::Matrix3d L = D * Vec3(g.spacing[0], g.spacing[1], g.spacing[2]).asDiagonal();
    const Eigen::Matrix3d Li = L.inverse();
    for (const auto& n : t.nodes) {
      const bool id = n.rotation.w() == 1 && n.rotation.x() == 0 && n.rotation.y() == 0 && n.rotation.z() == 0;
      identity.push_back(id);
      const Eigen::Matrix3d R = n.rotation.normalized().toRotationMatrix();
      fwd.push_back(id ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(Li * R * L));
      inv.push_back(id ? Eigen::Matrix3d::Identity() : Eigen::Matrix3d(Li * R.transpose() * L));
    }
  }
};

Vec3 rest_of(const TreeNode& n) { return Vec3(n.voxel[0], n.voxel[1], n.voxel[2]); }

template <class T>
Grid<T> inverse_map(const SkeletonTree& t, const Grid<T>& rest, const GreyOptions& opt, Progress& progress,
                    const Mask& object) {
  // A preview works on the coarse grid (object is the coarse posed union): coarse voxel i is
  // fine voxel L i, where its value is sampled from the full-resolution rest.
  const int L = opt.regrow.level;
  const Geometry grid = coarse_geometry(t.grid, L);
  Grid<T> out(coarse_geometry(rest.geometry(), L), saturate<T>(opt.background));
  std::optional<Mask> own_rest;
  if (!opt.rest_object) own_rest = rest_object(t, opt.regrow);
  const Mask& rest_obj = opt.rest_object ? *opt.rest_object : *own_rest;
  const Norm norm(t.metric, opt.regrow.shape, grid);
  const NodeMaps maps(t);
  const double to_coarse = 1.0 / L, radius_scale = coarse_radius_scale(t.metric, L);
  const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
  struct Box {
    int lo[3], hi[3];
  };
  std::vector<Box> boxes(t.nodes.size());
  std::vector<std::size_t> order;
  for (std::size_t n = 0; n < t.nodes.size(); ++n) {
    const TreeNode& nd = t.nodes[n];
    const Vec3 e = norm.extent(nd.dt * radius_scale, t.metric);
    const Vec3 c = nd.position * to_coarse;
    const int dims[3] = {nx, ny, nz};
    bool empty = !(nd.dt > 0) || !nd.position.allFinite();
    for (int a = 0; a < 3 && !empty; ++a) {
      const double lo = std::floor(c[a] - e[a]), hi = std::ceil(c[a] + e[a]);
      if (hi < 0 || lo > dims[a] - 1) empty = true;
      boxes[n].lo[a] = int(std::max(0.0, lo));
      boxes[n].hi[a] = int(std::min(double(dims[a] - 1), hi));
    }
    if (!empty) order.push_back(n);
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return boxes[a].lo[2] < boxes[b].lo[2] || (boxes[a].lo[2] == boxes[b].lo[2] && a < b);
  });
  const int slab = 4;
  tbb::parallel_for(tbb::blocked_range<int>(0, (nz + slab - 1) / slab), [&](const auto& r) {
    progress.check();
    std::vector<double> margin;
    std::vector<int> best;
    for (int s = r.begin(); s < r.end(); ++s) {
      const int za = s * slab, zb = std::min(nz - 1, za + slab - 1);
      const std::size_t plane = std::size_t(nx) * ny;
      margin.assign(plane * std::size_t(zb - za + 1), -std::numeric_limits<double>::infinity());
      best.assign(margin.size(), -1);
      // The best node of a voxel: the largest margin r - N(q - c). Where it is positive (q in
      // that node's ball) only the nodes whose balls hold q can reach it, so the first pass scans
      // each node's ball rows, widened by a voxel (a superset: the comparison below decides).
      // Voxels whose best margin is not positive (held only by a rig's join balls) get the exact
      // search over every box in a second pass, on their rows only.
      auto visit = [&](std::size_t n, bool spans, const std::vector<char>* redo) {
        const Box& b = boxes[n];
        const TreeNode& nd = t.nodes[n];
        const Vec3 c = nd.position * to_coarse;
        const double r = nd.dt * radius_scale;
        for (int k = std::max(za, b.lo[2]); k <= std::min(zb, b.hi[2]); ++k)
          for (int j = b.lo[1]; j <= b.hi[1]; ++j) {
            const std::size_t row = std::size_t(k - za) * plane + std::size_t(j) * nx;
            if (redo && !(*redo)[row / std::size_t(nx)]) continue;
            int i0 = b.lo[0], i1 = b.hi[0];
            if (spans) {
              const double h = norm.row_half_width(r, j - c.y(), k - c.z());
              if (h < 0) continue;
              if (std::isfinite(h)) {
                i0 = std::max(i0, int(std::floor(c.x() - h)) - 1);
                i1 = std::min(i1, int(std::ceil(c.x() + h)) + 1);
              }
            }
            const std::uint8_t* in = &object(0, j, k);
            for (int i = i0; i <= i1; ++i) {
              if (!in[i]) continue;
              double& cur = margin[row + std::size_t(i)];  // (a positive one cannot change in pass 2)
              const double m = r - norm(i - c.x(), j - c.y(), k - c.z());
              if (m > cur) cur = m, best[row + std::size_t(i)] = int(n);  // nodes come in id order per box start
              else if (m == cur && int(n) < best[row + std::size_t(i)]) best[row + std::size_t(i)] = int(n);
            }
          }
      };
      for (std::size_t n : order) {
        if (boxes[n].lo[2] > zb) break;
        if (boxes[n].hi[2] >= za) visit(n, true, nullptr);
      }
      // Rows with an object voxel whose best margin is not positive: searched again, exactly.
      std::vector<char> redo(std::size_t(zb - za + 1) * ny, 0);
      bool any = false;
      for (int k = za; k <= zb; ++k)
        for (int j = 0; j < ny; ++j) {
          const std::uint8_t* in = &object(0, j, k);
          const std::size_t row = std::size_t(k - za) * plane + std::size_t(j) * nx;
          for (int i = 0; i < nx; ++i)
            if (in[i] && !(margin[row + std::size_t(i)] > 0)) {
              margin[row + std::size_t(i)] = -std::numeric_limits<double>::infinity();
              best[row + std::size_t(i)] = -1;
              redo[row / std::size_t(nx)] = 1;
              any = true;
            }
        }
      if (any)
        for (std::size_t n : order) {
          if (boxes[n].lo[2] > zb) break;
          if (boxes[n].hi[2] >= za) visit(n, false, &redo);
        }
      for (int k = za; k <= zb; ++k)
        for (int j = 0; j < ny; ++j) {
          const std::uint8_t* in = &object(0, j, k);
          T* o = &out(0, j, k);
          const std::size_t row = std::size_t(k - za) * plane + std::size_t(j) * nx;
          for (int i = 0; i < nx; ++i) {
            const int m = in[i] ? best[row + std::size_t(i)] : -1;
            if (m < 0) continue;
            const TreeNode& nd = t.nodes[std::size_t(m)];
            const Vec3 q(double(L) * i, double(L) * j, double(L) * k);
            const Vec3 src = maps.identity[std::size_t(m)] && nd.position == rest_of(nd)
                                 ? q
                                 : Vec3(rest_of(nd) + maps.inv[std::size_t(m)] * (q - nd.position));
            o[i] = opt.labels ? sample_label(rest, rest_obj, src, rest_of(nd))
                              : saturate<T>(sample_object(rest, rest_obj, src, rest_of(nd)));
          }
        }
    }
    progress.update("values", double(r.end()) * slab / std::max(1, nz));
  });
  return out;
}

template <class T>
Grid<T> forward_map(const SkeletonTree& t, const Grid<T>& rest, const GreyOptions& opt, Progress& progress) {
  const Geometry& g = rest.geometry();
  const int nx = g.dims[0], ny = g.dims[1], nz = g.dims[2];
  const Norm norm(t.metric, opt.regrow.shape, t.grid);
  const NodeMaps maps(t);
  const auto s2 = squared_spacing(g.spacing);
  std::vector<double> sum(g.voxel_count(), 0.0);
  std::vector<std::uint32_t> count(g.voxel_count(), 0);
  for (std::size_t n = 0; n < t.nodes.size(); ++n) {
    if ((n & 255) == 0) {
      progress.check();
      progress.update("values", double(n) / double(t.nodes.size()));
    }
    const TreeNode& nd = t.nodes[n];
    const Vec3 c = rest_of(nd);
    const Vec3 e = norm.extent(nd.dt, t.metric);
    const int lo[3] = {std::max(0, int(std::floor(c.x() - e.x()))), std::max(0, int(std::floor(c.y() - e.y()))),
                       std::max(0, int(std::floor(c.z() - e.z())))};
    const int hi[3] = {std::min(nx - 1, int(std::ceil(c.x() + e.x()))), std::min(ny - 1, int(std::ceil(c.y() + e.y()))),
                       std::min(nz - 1, int(std::ceil(c.z() + e.z())))};
    for (int k = lo[2]; k <= hi[2]; ++k)
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const int dx = i - nd.voxel[0], dy = j - nd.voxel[1], dz = k - nd.voxel[2];
          const bool in = t.metric.kind == MetricKind::euclidean ? squared_distance(s2, dx, dy, dz) < nd.dt * nd.dt
                                                                 : norm(dx, dy, dz) < nd.dt;
          if (!in) continue;
          const Vec3 q = nd.position + maps.fwd[n] * Vec3(dx, dy, dz);
          const long qi = std::lround(q.x()), qj = std::lround(q.y()), qk = std::lround(q.z());
          if (qi < 0 || qj < 0 || qk < 0 || qi >= nx || qj >= ny || qk >= nz) continue;
          const std::size_t o = std::size_t(qi) + std::size_t(nx) * (std::size_t(qj) + std::size_t(ny) * std::size_t(qk));
          sum[o] += double(rest(i, j, k));
          ++count[o];
        }
  }
  Grid<T> out(g, saturate<T>(opt.background));
  T* o = out.data();
  for (std::size_t i = 0; i < sum.size(); ++i)
    if (count[i]) o[i] = saturate<T>(sum[i] / count[i]);
  return out;
}

}  // namespace

Mask rest_object(const SkeletonTree& tree, const RegrowOptions& opt) {
  SkeletonTree at_rest = tree;
  for (auto& n : at_rest.nodes) n.position = rest_of(n);
  RegrowOptions o = opt;
  o.level = 1;
  return reconstruct(at_rest, o);
}

AnyGrid regrow_values(const SkeletonTree& posed, const AnyGrid& rest, const GreyOptions& opt, Progress& progress,
                      Mask* posed_object) {
  const Geometry& g = geometry_of(rest);
  if (g.dims != posed.grid.dims)
    throw InvalidData("the rest volume is " + std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" +
                      std::to_string(g.dims[2]) + " but the tree's grid is " + std::to_string(posed.grid.dims[0]) + "x" +
                      std::to_string(posed.grid.dims[1]) + "x" + std::to_string(posed.grid.dims[2]));
  for (int a = 0; a < 3; ++a)
    if (std::abs(g.spacing[std::size_t(a)] - posed.grid.spacing[std::size_t(a)]) > 1e-6 * posed.grid.spacing[std::size_t(a)] ||
        std::abs(g.origin[std::size_t(a)] - posed.grid.origin[std::size_t(a)]) > 1e-4)
      throw InvalidData("the rest volume's spacing or origin differs from the tree's grid");
  if (!std::isfinite(opt.background)) throw InvalidArgument("the background value must be finite");
  if (opt.mapping == ValueMapping::forward && opt.regrow.level != 1)
    throw InvalidArgument("a preview level needs the inverse map");
  if (opt.rest_object && opt.rest_object->dims() != posed.grid.dims)
    throw InvalidArgument("the rest object is not on the tree's grid");
  if (opt.labels && opt.mapping == ValueMapping::forward)
    throw InvalidArgument("labels are carried by the inverse map; the forward map averages values");
  // The posed union: the inverse mapping fills it, and callers may want it too.
  Mask object;
  if (opt.mapping == ValueMapping::inverse || posed_object) object = reconstruct(posed, opt.regrow, progress);
  AnyGrid out = std::visit(
      [&](const auto& r) -> AnyGrid {
        return opt.mapping == ValueMapping::inverse ? AnyGrid(inverse_map(posed, r, opt, progress, object))
                                                    : AnyGrid(forward_map(posed, r, opt, progress));
      },
      rest);
  if (posed_object) *posed_object = std::move(object);
  return out;
}

}  // namespace voxrig
