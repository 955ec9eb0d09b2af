#include "voxrig/tree/skeleton_tree.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <string>

#include "voxrig/core/error.hpp"

namespace voxrig {

Provenance Provenance::of(const Skeleton& s, const TreeOptions& tree) {
  Provenance p;
  p.grid = s.grid;
  p.metric = s.metric;
  p.thinness = s.thinness;
  p.alpha = tree.alpha;
  p.lossless = s.lossless;
  p.cull_distance = tree.cull_distance;
  p.object_voxels = s.object_voxels;
  return p;
}

Provenance Provenance::of(const Geometry& grid, const ResolvedSkeleton& skeleton, const TreeOptions& tree,
                          std::uint64_t objects) {
  Provenance p;
  p.grid = grid;
  p.metric = skeleton.metric;
  p.thinness = skeleton.thinness;
  p.alpha = tree.alpha;
  p.lossless = skeleton.lossless;
  p.cull_distance = tree.cull_distance;
  p.object_voxels = objects;
  return p;
}

SkeletonOptions Provenance::skeleton_options() const {
  return {.thinness = thinness, .lossless = lossless, .metric = metric.kind};
}

TreeOptions Provenance::tree_options() const { return {.alpha = alpha, .cull_distance = cull_distance}; }

Skeleton Provenance::skeleton_header() const {
  Skeleton s;
  s.grid = grid;
  s.metric = metric;
  s.thinness = thinness;
  s.lossless = lossless;
  s.object_voxels = object_voxels;
  return s;
}

void TreeOptions::validate() const {
  if (!std::isfinite(alpha) || alpha < 0 || alpha > 1)
    throw InvalidArgument("alpha " + std::to_string(alpha) + " is outside [0, 1]");
  if (cull_distance && (!std::isfinite(*cull_distance) || *cull_distance <= 0))
    throw InvalidArgument("cull distance must be a positive length");
}

std::vector<std::vector<int>> SkeletonTree::children() const {
  std::vector<std::vector<int>> c(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].parent >= 0) c[std::size_t(nodes[i].parent)].push_back(int(i));
  return c;
}

std::vector<std::vector<int>> SkeletonTree::adjacency() const {
  std::vector<std::vector<int>> a(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].parent >= 0) {
      a[i].push_back(nodes[i].parent);
      a[std::size_t(nodes[i].parent)].push_back(int(i));
    }
  return a;
}

namespace {

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(int n) : p(static_cast<std::size_t>(n)) { std::iota(p.begin(), p.end(), 0); }
  int find(int x) {
    while (p[std::size_t(x)] != x) {
      p[std::size_t(x)] = p[std::size_t(p[std::size_t(x)])];
      x = p[std::size_t(x)];
    }
    return x;
  }
  bool unite(int a, int b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    if (a > b) std::swap(a, b);
    p[std::size_t(b)] = a;
    return true;
  }
};

// The one expression of W(u,v) = alpha*|u-v|_2 + |D(u) - D(v)|, D = (1-alpha)*dt_length*dt
// (method §3). Every routine, the exported edge_weight() too, evaluates exactly this, so the
// comparisons that make the MST unique see bit-identical weights.
inline double weight_of(const Vec3& pu, const Vec3& pv, double Du, double Dv, double alpha) {
  const Vec3 d = pu - pv;
  return alpha * std::sqrt(d.x() * d.x() + d.y() * d.y() + d.z() * d.z()) + std::abs(Du - Dv);
}

inline double scaled_dt(const MstPoints& p, double alpha, int u) { return (1.0 - alpha) * p.dt_length * p.dt[std::size_t(u)]; }

// Weight evaluation shared by every routine: D precomputed once.
struct EdgeMetric {
  const std::vector<Vec3>& P;
  std::vector<double> D;
  double alpha;
  EdgeMetric(const MstPoints& pts, double a) : P(pts.position), D(pts.dt.size()), alpha(a) {
    for (std::size_t i = 0; i < D.size(); ++i) D[i] = scaled_dt(pts, a, int(i));
  }
  double dist2(int u, int v) const { return (P[std::size_t(u)] - P[std::size_t(v)]).squaredNorm(); }
  double w(int u, int v) const { return weight_of(P[std::size_t(u)], P[std::size_t(v)], D[std::size_t(u)], D[std::size_t(v)], alpha); }
};

// The strict total order on edges that makes the MST unique.
struct Cand {
  double w = std::numeric_limits<double>::infinity();
  int a = -1, b = -1;  // a < b
  bool operator<(const Cand& o) const {
    if (w != o.w) return w < o.w;
    if (a != o.a) return a < o.a;
    return b < o.b;
  }
};
inline Cand make_cand(double w, int u, int v) { return u < v ? Cand{w, u, v} : Cand{w, v, u}; }

struct KdNode {
  double lo[4], hi[4];  // box of P (0..2) and D (3)
  int begin, end;       // range in perm
  int left = -1, right = -1;
};

class KdTree {
 public:
  static constexpr int kLeaf = 8;
  KdTree(const EdgeMetric& m, int n) : m_(m), perm_(static_cast<std::size_t>(n)) {
    std::iota(perm_.begin(), perm_.end(), 0);
    nodes_.reserve(std::size_t(2 * n / kLeaf + 8));
    if (n > 0) build(0, n);
  }
  const std::vector<KdNode>& nodes() const { return nodes_; }
  const std::vector<int>& perm() const { return perm_; }

 private:
  double coord(int i, int d) const { return d < 3 ? m_.P[std::size_t(i)][d] : m_.D[std::size_t(i)]; }
  int build(int begin, int end) {
    const int id = int(nodes_.size());
    nodes_.push_back({});
    KdNode nd;
    nd.begin = begin, nd.end = end;
    for (int d = 0; d < 4; ++d) nd.lo[d] = std::numeric_limits<double>::infinity(), nd.hi[d] = -nd.lo[d];
    for (int t = begin; t < end; ++t)
      for (int d = 0; d < 4; ++d) {
        const double c = coord(perm_[std::size_t(t)], d);
        nd.lo[d] = std::min(nd.lo[d], c);
        nd.hi[d] = std::max(nd.hi[d], c);
      }
    if (end - begin > kLeaf) {
      // Split the widest extent as the metric sees it.
      int best = 0;
      double ext = -1;
      for (int d = 0; d < 4; ++d) {
        const double e = (nd.hi[d] - nd.lo[d]) * (d < 3 ? m_.alpha : 1.0);
        if (e > ext) ext = e, best = d;
      }
      if (ext > 0) {
        const int mid = begin + (end - begin) / 2;
        std::nth_element(perm_.begin() + begin, perm_.begin() + mid, perm_.begin() + end,
                         [&](int a, int b) {
                           const double ca = coord(a, best), cb = coord(b, best);
                           return ca < cb || (ca == cb && a < b);
                         });
        nd.left = build(begin, mid);
        nd.right = build(mid, end);
      }
    }
    nodes_[std::size_t(id)] = nd;
    return id;
  }
  const EdgeMetric& m_;
  std::vector<int> perm_;
  std::vector<KdNode> nodes_;
};

// Lower bound of W from point q to any point of the box; also the spatial gap squared.
inline double box_bound(const EdgeMetric& m, int q, const KdNode& nd, double* gap2) {
  const Vec3& p = m.P[std::size_t(q)];
  double g[3];
  for (int d = 0; d < 3; ++d) {
    const double c = p[d];
    g[d] = c < nd.lo[d] ? nd.lo[d] - c : (c > nd.hi[d] ? c - nd.hi[d] : 0.0);
  }
  const double dq = m.D[std::size_t(q)];
  const double gd = dq < nd.lo[3] ? nd.lo[3] - dq : (dq > nd.hi[3] ? dq - nd.hi[3] : 0.0);
  *gap2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
  return m.alpha * std::sqrt(*gap2) + gd;
}

// The points' extent and, along each axis, the smallest positive gap between two coordinates
// (the lattice step, where they lie on a lattice; 0 along an axis where all agree).
struct Steps {
  Vec3 step = Vec3::Zero(), lo = Vec3::Zero(), hi = Vec3::Zero();
};

Steps steps_of(const EdgeMetric& m, int n) {
  Steps s;
  if (n < 1) return s;
  std::vector<double> c(static_cast<std::size_t>(n));
  for (int a = 0; a < 3; ++a) {
    for (int i = 0; i < n; ++i) c[std::size_t(i)] = m.P[std::size_t(i)][a];
    std::sort(c.begin(), c.end());
    double gap = std::numeric_limits<double>::infinity();
    for (int i = 1; i < n; ++i)
      if (c[std::size_t(i)] > c[std::size_t(i - 1)]) gap = std::min(gap, c[std::size_t(i)] - c[std::size_t(i - 1)]);
    s.step[a] = std::isfinite(gap) ? gap : 0;
    s.lo[a] = c.front(), s.hi[a] = c.back();
  }
  return s;
}

// Phase 1 (exact short-range Kruskal): every edge of the minimum spanning forest of the graph of
// pairs closer than r whose weight is below alpha*r belongs to the MST of the complete graph (a
// cycle on which such an edge is the heaviest has only edges shorter than r, so it lies in that
// graph too). On lattice skeletons r = the diagonal lattice step joins most points at once,
// leaving Boruvka a few components. Returns the edges added to uf.
std::vector<Cand> short_range_edges(const EdgeMetric& m, int n, double alpha, double cull2, const Steps& steps, UnionFind& uf) {
  std::vector<Cand> out;
  if (n < 64 || alpha <= 0) return out;
  // r reaches the 26 neighbours of a lattice point (the diagonal step) and no further than needed.
  const Vec3 &step = steps.step, &lo = steps.lo, &hi = steps.hi;
  if (step.minCoeff() <= 0) return out;
  double r = step.norm() * (1 + 1e-9);
  if (std::isfinite(cull2)) r = std::min(r, std::sqrt(cull2));
  if (!(r > 0)) return out;
  // Dense cell grid of side r (skipped when it would be much larger than the point set).
  Index3 cells;
  double ncell = 1;
  for (int a = 0; a < 3; ++a) {
    cells[a] = int(std::floor((hi[a] - lo[a]) / r)) + 1;
    ncell *= cells[a];
  }
  if (ncell > 16.0 * n + 1024) return out;
  auto cell_of = [&](int i, int a) { return std::min(cells[a] - 1, int((m.P[std::size_t(i)][a] - lo[a]) / r)); };
  const std::size_t C = std::size_t(ncell);
  std::vector<int> start(C + 1, 0), order(static_cast<std::size_t>(n));
  std::vector<std::size_t> key(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    key[std::size_t(i)] = std::size_t(cell_of(i, 0)) + std::size_t(cells[0]) * (std::size_t(cell_of(i, 1)) + std::size_t(cells[1]) * std::size_t(cell_of(i, 2)));
    ++start[key[std::size_t(i)] + 1];
  }
  for (std::size_t c = 0; c < C; ++c) start[c + 1] += start[c];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i = 0; i < n; ++i) order[std::size_t(fill[key[std::size_t(i)]]++)] = i;
  }
  const double r2 = r * r, wmax = alpha * r;
  tbb::enumerable_thread_specific<std::vector<Cand>> local;
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 1024), [&](const tbb::blocked_range<int>& rg) {
    auto& mine = local.local();
    for (int i = rg.begin(); i < rg.end(); ++i) {
      const int cx = cell_of(i, 0), cy = cell_of(i, 1), cz = cell_of(i, 2);
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = cx + dx, y = cy + dy, z = cz + dz;
            if (x < 0 || y < 0 || z < 0 || x >= cells[0] || y >= cells[1] || z >= cells[2]) continue;
            const std::size_t c = std::size_t(x) + std::size_t(cells[0]) * (std::size_t(y) + std::size_t(cells[1]) * std::size_t(z));
            for (int t = start[c]; t < start[c + 1]; ++t) {
              const int j = order[std::size_t(t)];
              if (j <= i) continue;
              const double d2 = m.dist2(i, j);
              if (d2 > r2 || d2 > cull2) continue;
              const double w = m.w(i, j);
              if (w < wmax) mine.push_back(make_cand(w, i, j));
            }
          }
    }
  });
  std::vector<Cand> pairs;
  for (auto& v : local) pairs.insert(pairs.end(), v.begin(), v.end());
  tbb::parallel_sort(pairs.begin(), pairs.end());
  for (const Cand& c : pairs)
    if (uf.unite(c.a, c.b)) out.push_back(c);
  return out;
}

// The 26 lattice neighbours of every point, where the points lie on one lattice (as skeletal
// voxels do: their indexes, times the spacing off an isotropic grid): CSR lists, and `far`, a
// weight every pair of non-neighbours reaches (they are at least two steps apart along some
// axis, so W >= alpha * 2 * least step). A point whose lightest foreign neighbour weighs less
// than `far` has found its lightest foreign edge without a search. Empty (far = 0) for points
// off a lattice.
struct Lattice {
  std::vector<int> start, nb;
  double far = 0;
};

constexpr int kReach = 1, kOffsets = (2 * kReach + 1) * (2 * kReach + 1);

Lattice lattice_neighbours(const EdgeMetric& m, int n, double alpha, const Steps& steps) {
  Lattice out;
  if (n < 2 || !(alpha > 0)) return out;
  const Vec3 &step = steps.step, &lo = steps.lo;
  double least = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a)
    if (step[a] > 0) least = std::min(least, step[a]);
  if (!std::isfinite(least)) return out;  // every point at one place
  // Integer keys, kept only where every coordinate is its key's lattice point to rounding.
  std::vector<std::array<long long, 3>> key(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    for (int a = 0; a < 3; ++a) {
      long long k = 0;
      if (step[a] > 0) {
        const double t = (m.P[std::size_t(i)][a] - lo[a]) / step[a];
        if (!(t < 4e15)) return out;
        k = std::llround(t);
        if (std::abs(double(k) - t) > 1e-6) return out;
      }
      key[std::size_t(i)][std::size_t(a)] = k;
    }
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  auto raster = [&](int u, int v) {
    const auto &a = key[std::size_t(u)], &b = key[std::size_t(v)];
    if (a[2] != b[2]) return a[2] < b[2];
    if (a[1] != b[1]) return a[1] < b[1];
    if (a[0] != b[0]) return a[0] < b[0];
    return u < v;
  };
  std::sort(order.begin(), order.end(), raster);
  // Rows (y, z) of the raster order, and for each row and each offset (dy, dz) the row
  // it meets (or -1): the offset keeps the order, so one pointer per offset walks the rows once.
  std::vector<int> row_start;
  for (int t = 0; t < n; ++t) {
    const auto& k = key[std::size_t(order[std::size_t(t)])];
    if (t == 0 || k[1] != key[std::size_t(order[std::size_t(t - 1)])][1] || k[2] != key[std::size_t(order[std::size_t(t - 1)])][2])
      row_start.push_back(t);
  }
  const int rows = int(row_start.size());
  row_start.push_back(n);
  auto row_yz = [&](int r) -> const std::array<long long, 3>& { return key[std::size_t(order[std::size_t(row_start[std::size_t(r)])])]; };
  std::vector<std::array<int, kOffsets>> meets(static_cast<std::size_t>(rows));
  for (int dz = -kReach, o = 0; dz <= kReach; ++dz)
    for (int dy = -kReach; dy <= kReach; ++dy, ++o) {
      int s2 = 0;
      for (int r = 0; r < rows; ++r) {
        const long long ty = row_yz(r)[1] + dy, tz = row_yz(r)[2] + dz;
        while (s2 < rows && (row_yz(s2)[2] < tz || (row_yz(s2)[2] == tz && row_yz(s2)[1] < ty))) ++s2;
        meets[std::size_t(r)][std::size_t(o)] = (s2 < rows && row_yz(s2)[2] == tz && row_yz(s2)[1] == ty) ? s2 : -1;
      }
    }
  // Two walks over the same pairs: the first counts each point's neighbours, the second files them.
  out.start.assign(std::size_t(n) + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      for (int i = 0; i < n; ++i) out.start[std::size_t(i) + 1] += out.start[std::size_t(i)];
      out.nb.resize(std::size_t(out.start[std::size_t(n)]));
      fill.assign(out.start.begin(), out.start.end() - 1);
    }
    for (int r = 0; r < rows; ++r)
      for (int o = 0; o < kOffsets; ++o) {
        const int s2 = meets[std::size_t(r)][std::size_t(o)];
        if (s2 < 0) continue;
        // Both rows ascend in x: the window [x - kReach, x + kReach] of the met row only moves right.
        int w0 = row_start[std::size_t(s2)];
        const int e2 = row_start[std::size_t(s2) + 1];
        for (int t = row_start[std::size_t(r)]; t < row_start[std::size_t(r) + 1]; ++t) {
          const int i = order[std::size_t(t)];
          const long long x = key[std::size_t(i)][0];
          while (w0 < e2 && key[std::size_t(order[std::size_t(w0)])][0] < x - kReach) ++w0;
          for (int u = w0; u < e2 && key[std::size_t(order[std::size_t(u)])][0] <= x + kReach; ++u) {
            const int j = order[std::size_t(u)];
            if (j == i) continue;
            if (pass == 0) ++out.start[std::size_t(i) + 1];
            else out.nb[std::size_t(fill[std::size_t(i)]++)] = j;
          }
        }
      }
  }
  out.far = alpha * (kReach + 1) * least * (1 - 1e-5);  // the keys sit within 1e-6 steps of their points
  return out;
}

void atomic_min(std::atomic<double>& a, double v) {
  double cur = a.load(std::memory_order_relaxed);
  while (v < cur && !a.compare_exchange_weak(cur, v, std::memory_order_relaxed)) {
  }
}

}  // namespace

double edge_weight(const MstPoints& p, double alpha, int u, int v) {
  return weight_of(p.position[std::size_t(u)], p.position[std::size_t(v)], scaled_dt(p, alpha, u), scaled_dt(p, alpha, v), alpha);
}

std::vector<WeightedEdge> minimum_spanning_forest(const MstPoints& pts, double alpha,
                                                  std::optional<double> cull, Progress& progress) {
  const int n = int(pts.position.size());
  if (pts.dt.size() != pts.position.size()) throw InvalidArgument("MST points: size mismatch");
  std::vector<WeightedEdge> result;
  if (n < 2) return result;
  const EdgeMetric m(pts, alpha);
  const KdTree kd(m, n);
  const auto& nodes = kd.nodes();
  const auto& perm = kd.perm();
  const double cull2 = cull ? (*cull) * (*cull) : std::numeric_limits<double>::infinity();

  UnionFind uf(n);
  int components = n;
  const Steps steps = steps_of(m, n);
  for (const Cand& c : short_range_edges(m, n, alpha, cull2, steps, uf)) {
    result.push_back({c.a, c.b, c.w});
    --components;
  }
  std::vector<int> comp(static_cast<std::size_t>(n));
  std::vector<int> label(nodes.size());
  std::vector<Cand> point_best(static_cast<std::size_t>(n));
  std::vector<Cand> comp_best(static_cast<std::size_t>(n));
  std::vector<std::atomic<double>> bound(static_cast<std::size_t>(n));
  // Across rounds: a point's lightest edge to another component can only grow heavier as the
  // components merge (fewer points are foreign), and stays the same while its far end is still
  // foreign. So a point whose exact best still leaves its component is not searched again, and
  // one whose best is known to weigh at least `lower` is skipped while its component has a
  // candidate lighter than that. `exact`: point_best is the point's own lightest edge (no subtree
  // its component's bound cut could hold a lighter one); `current`: point_best is a candidate
  // this round.
  std::vector<char> exact(static_cast<std::size_t>(n), 0), current(static_cast<std::size_t>(n), 0);
  std::vector<double> lower(static_cast<std::size_t>(n), 0.0);
  // Where the short-range pass joined most points (a dense skeleton), few are left to search and
  // the lists would cost the most: the pass is for sparse ones (a label's, thinned apart).
  const Lattice lat = components > n / 2 ? lattice_neighbours(m, n, alpha, steps) : Lattice{};
  const bool on_lattice = !lat.nb.empty();
  for (int round = 0; components > 1; ++round) {
    progress.check();
    for (int i = 0; i < n; ++i) comp[std::size_t(i)] = uf.find(i);
    // Component label of every k-d node (-1 when mixed), children before parents.
    for (int id = int(nodes.size()) - 1; id >= 0; --id) {
      const KdNode& nd = nodes[std::size_t(id)];
      int l;
      if (nd.left < 0) {
        l = comp[std::size_t(perm[std::size_t(nd.begin)])];
        for (int t = nd.begin + 1; t < nd.end && l >= 0; ++t)
          if (comp[std::size_t(perm[std::size_t(t)])] != l) l = -1;
      } else {
        const int a = label[std::size_t(nd.left)], b = label[std::size_t(nd.right)];
        l = (a == b) ? a : -1;
      }
      label[std::size_t(id)] = l;
    }
    for (int i = 0; i < n; ++i) bound[std::size_t(i)].store(std::numeric_limits<double>::infinity());
    for (int i = 0; i < n; ++i) {
      const Cand& c = point_best[std::size_t(i)];
      const std::size_t ci = std::size_t(comp[std::size_t(i)]);
      current[std::size_t(i)] = exact[std::size_t(i)] && comp[std::size_t(c.a == i ? c.b : c.a)] != int(ci);
      if (current[std::size_t(i)] && c.w < bound[ci].load(std::memory_order_relaxed)) bound[ci].store(c.w, std::memory_order_relaxed);
    }
    // On a lattice, each point first reads its neighbours: one lighter than `far` is its lightest
    // foreign edge; else every foreign edge weighs at least `far`, which often rules the point out
    // as its component's best, and the lightest neighbour seeds its search.
    if (on_lattice)
      tbb::parallel_for(tbb::blocked_range<int>(0, n, 1024), [&](const tbb::blocked_range<int>& r) {
        for (int q = r.begin(); q < r.end(); ++q) {
          if (current[std::size_t(q)]) continue;
          const int cq = comp[std::size_t(q)];
          Cand best;
          for (int k = lat.start[std::size_t(q)]; k < lat.start[std::size_t(q) + 1]; ++k) {
            const int j = lat.nb[std::size_t(k)];
            if (comp[std::size_t(j)] == cq || (cull && m.dist2(q, j) > cull2)) continue;
            const Cand c = make_cand(m.w(q, j), q, j);
            if (c < best) best = c;
          }
          point_best[std::size_t(q)] = best;
          if (best.w < lat.far) {
            exact[std::size_t(q)] = current[std::size_t(q)] = 1;
            lower[std::size_t(q)] = best.w;
            atomic_min(bound[std::size_t(cq)], best.w);
          } else {
            exact[std::size_t(q)] = 0;  // the seed is no point's own best yet
            lower[std::size_t(q)] = std::max(lower[std::size_t(q)], lat.far);
          }
        }
      });
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 256), [&](const tbb::blocked_range<int>& r) {
      int stack[128];
      for (int t = r.begin(); t < r.end(); ++t) {
        const int q = perm[std::size_t(t)];  // k-d order: neighbours share cache and bounds
        if (current[std::size_t(q)]) continue;
        const int cq = comp[std::size_t(q)];
        std::atomic<double>& cb = bound[std::size_t(cq)];
        if (lower[std::size_t(q)] > cb.load(std::memory_order_relaxed)) continue;  // cannot be its component's best
        Cand best = on_lattice ? point_best[std::size_t(q)] : Cand{};  // a foreign neighbour, or none
        double cut = std::numeric_limits<double>::infinity();  // least bound of a subtree cut by cb
        int sp = 0;
        stack[sp++] = 0;
        while (sp > 0) {
          const KdNode& nd = nodes[std::size_t(stack[--sp])];
          if (label[std::size_t(&nd - nodes.data())] == cq) continue;
          double gap2;
          const double lb = box_bound(m, q, nd, &gap2);
          if (lb > best.w || gap2 > cull2) continue;
          if (lb > cb.load(std::memory_order_relaxed)) {  // cut for its component: remembered
            cut = std::min(cut, lb);
            continue;
          }
          if (nd.left < 0) {
            for (int s = nd.begin; s < nd.end; ++s) {
              const int j = perm[std::size_t(s)];
              if (comp[std::size_t(j)] == cq) continue;
              if (cull && m.dist2(q, j) > cull2) continue;
              const Cand c = make_cand(m.w(q, j), q, j);
              if (c < best) {
                best = c;
                atomic_min(cb, c.w);
              }
            }
          } else {
            // Nearer child last so it is popped first.
            double ga, gb;
            const double la = box_bound(m, q, nodes[std::size_t(nd.left)], &ga);
            const double lbb = box_bound(m, q, nodes[std::size_t(nd.right)], &gb);
            if (la <= lbb) {
              stack[sp++] = nd.right;
              stack[sp++] = nd.left;
            } else {
              stack[sp++] = nd.left;
              stack[sp++] = nd.right;
            }
          }
        }
        // Nothing in a subtree cut for the component weighs less than its bound: where the best
        // found is lighter than every such bound, it is the point's own; else the point's own is
        // at least the lesser of the two.
        point_best[std::size_t(q)] = best;
        exact[std::size_t(q)] = best.a >= 0 && best.w < cut;
        lower[std::size_t(q)] = std::max(lower[std::size_t(q)], std::min(best.w, cut));
        current[std::size_t(q)] = best.a >= 0;
      }
    });
    for (int i = 0; i < n; ++i) comp_best[std::size_t(i)] = Cand{};
    for (int i = 0; i < n; ++i) {
      if (!current[std::size_t(i)]) continue;
      Cand& c = comp_best[std::size_t(comp[std::size_t(i)])];
      if (point_best[std::size_t(i)] < c) c = point_best[std::size_t(i)];
    }
    std::vector<Cand> chosen;
    for (int i = 0; i < n; ++i)
      if (comp[std::size_t(i)] == i && comp_best[std::size_t(i)].a >= 0)
        chosen.push_back(comp_best[std::size_t(i)]);
    std::sort(chosen.begin(), chosen.end());
    int added = 0;
    for (const Cand& c : chosen)
      if (uf.unite(c.a, c.b)) {
        result.push_back({c.a, c.b, c.w});
        ++added;
      }
    components -= added;
    progress.update("tree", 1.0 - double(components - 1) / std::max(1, n - 1));
    if (added == 0) break;  // culling left a forest
  }
  std::sort(result.begin(), result.end(), [](const WeightedEdge& x, const WeightedEdge& y) {
    return x.u < y.u || (x.u == y.u && x.v < y.v);
  });
  return result;
}

std::vector<WeightedEdge> prim_complete_graph(const MstPoints& pts, double alpha) {
  const int n = int(pts.position.size());
  std::vector<WeightedEdge> out;
  if (n < 2) return out;
  std::vector<Cand> key(static_cast<std::size_t>(n));
  std::vector<char> in(static_cast<std::size_t>(n), 0);
  int cur = 0;
  in[0] = 1;
  for (int step = 1; step < n; ++step) {
    for (int v = 0; v < n; ++v)
      if (!in[std::size_t(v)]) {
        const Cand c = make_cand(edge_weight(pts, alpha, cur, v), cur, v);
        if (c < key[std::size_t(v)]) key[std::size_t(v)] = c;
      }
    int next = -1;
    for (int v = 0; v < n; ++v)
      if (!in[std::size_t(v)] && (next < 0 || key[std::size_t(v)] < key[std::size_t(next)])) next = v;
    in[std::size_t(next)] = 1;
    const Cand& c = key[std::size_t(next)];
    out.push_back({c.a, c.b, c.w});
    cur = next;
  }
  std::sort(out.begin(), out.end(), [](const WeightedEdge& x, const WeightedEdge& y) {
    return x.u < y.u || (x.u == y.u && x.v < y.v);
  });
  return out;
}

MstPoints mst_points(const Skeleton& s) {
  MstPoints p;
  const bool euclid = s.metric.kind == MetricKind::euclidean;
  const bool iso = s.grid.isotropic() && !euclid;
  const auto& sp = s.grid.spacing;
  p.dt_length = euclid ? 1.0 : (iso ? 1.0 / 3 : std::min({sp[0], sp[1], sp[2]}) / 3);
  p.position.reserve(s.voxels.size());
  p.dt.reserve(s.voxels.size());
  for (const auto& v : s.voxels) {
    Vec3 x(v.voxel[0], v.voxel[1], v.voxel[2]);
    if (!iso) x = x.cwiseProduct(Vec3(sp[0], sp[1], sp[2]));
    p.position.push_back(x);
    p.dt.push_back(v.dt);
  }
  return p;
}

SkeletonTree build_skeleton_tree(const Skeleton& s, const TreeOptions& opt, Progress& progress) {
  opt.validate();
  const int n = int(s.voxels.size());
  if (n == 0) throw InvalidData("the skeleton is empty: no voxel passes the thinness test");
  const MstPoints pts = mst_points(s);
  const auto edges = minimum_spanning_forest(pts, opt.alpha, opt.cull_distance, progress);

  SkeletonTree t;
  static_cast<Provenance&>(t) = Provenance::of(s, opt);
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(n));
  for (const auto& e : edges) {
    adj[std::size_t(e.u)].push_back(e.v);
    adj[std::size_t(e.v)].push_back(e.u);
    t.total_weight += e.w;
  }
  for (auto& a : adj) std::sort(a.begin(), a.end());
  // Components and their roots: largest DT, ties to the smallest raster index (input order).
  std::vector<int> comp(static_cast<std::size_t>(n), -1);
  std::vector<int> comp_root;
  for (int i = 0; i < n; ++i) {
    if (comp[std::size_t(i)] >= 0) continue;
    const int c = int(comp_root.size());
    int best = i;
    std::vector<int> stack{i};
    comp[std::size_t(i)] = c;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      if (s.voxels[std::size_t(u)].dt > s.voxels[std::size_t(best)].dt ||
          (s.voxels[std::size_t(u)].dt == s.voxels[std::size_t(best)].dt && u < best))
        best = u;
      for (int v : adj[std::size_t(u)])
        if (comp[std::size_t(v)] < 0) comp[std::size_t(v)] = c, stack.push_back(v);
    }
    comp_root.push_back(best);
  }
  std::sort(comp_root.begin(), comp_root.end(), [&](int a, int b) {
    const double da = s.voxels[std::size_t(a)].dt, db = s.voxels[std::size_t(b)].dt;
    return da > db || (da == db && a < b);
  });
  // Breadth-first numbering.
  std::vector<int> new_id(static_cast<std::size_t>(n), -1);
  std::vector<int> order;
  order.reserve(static_cast<std::size_t>(n));
  std::vector<int> parent_old(static_cast<std::size_t>(n), -1);
  for (int r : comp_root) {
    std::size_t head = order.size();
    order.push_back(r);
    new_id[std::size_t(r)] = int(order.size()) - 1;
    while (head < order.size()) {
      const int u = order[head++];
      for (int v : adj[std::size_t(u)])
        if (new_id[std::size_t(v)] < 0) {
          new_id[std::size_t(v)] = int(order.size());
          parent_old[std::size_t(v)] = u;
          order.push_back(v);
        }
    }
  }
  t.nodes.resize(static_cast<std::size_t>(n));
  for (int id = 0; id < n; ++id) {
    const int o = order[std::size_t(id)];
    const SkeletalVoxel& sv = s.voxels[std::size_t(o)];
    TreeNode& nd = t.nodes[std::size_t(id)];
    nd.voxel = sv.voxel;
    nd.position = Vec3(sv.voxel[0], sv.voxel[1], sv.voxel[2]);
    nd.dt = sv.dt;
    nd.cmb = sv.cmb;
    nd.parent = parent_old[std::size_t(o)] < 0 ? -1 : new_id[std::size_t(parent_old[std::size_t(o)])];
  }
  for (int r : comp_root) t.roots.push_back(new_id[std::size_t(r)]);
  t.root = t.roots.front();
  return t;
}

}  // namespace voxrig
