#include "voxrig/path/centerline.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/pose/armature.hpp"

namespace voxrig {

void PathOptions::validate() const {
  if (!(step > 0) || !std::isfinite(step)) throw InvalidArgument("the path step must be a number > 0 mm");
  if (!(clearance >= 0 && clearance < 1)) throw InvalidArgument("the clearance must be in [0, 1) of the local radius");
  if (!(smoothing >= 0 && smoothing <= 4)) throw InvalidArgument("the smoothing must be in [0, 4] local radii");
}

namespace {

std::string fmt3(const Vec3& v) {
  char b[96];
  std::snprintf(b, sizeof b, "%.6g,%.6g,%.6g", v.x(), v.y(), v.z());
  return b;
}

}  // namespace

double BallSet::ball_norm(const Vec3& d) const {
  if (tree_.metric.kind == MetricKind::euclidean) {
    const auto& sp = tree_.grid.spacing;
    return Vec3(sp[0] * d.x(), sp[1] * d.y(), sp[2] * d.z()).norm();
  }
  return norm_(d.x(), d.y(), d.z());
}

BallSet::BallSet(const SkeletonTree& tree) : tree_(tree), norm_(tree.metric.weights) {
  // Inner and outer Euclidean radii (mm) of a ball of radius 1: min and max of |S d| / N(d)
  // over lattice directions. The extreme directions of a 3x3x3 mask's norm are among these
  // (for <3,4,5>: (3,1,1) inside, (1,1,1) outside).
  double inner = std::numeric_limits<double>::infinity(), outer = 0;
  for (int dz = -4; dz <= 4; ++dz)
    for (int dy = -4; dy <= 4; ++dy)
      for (int dx = -4; dx <= 4; ++dx) {
        if (!dx && !dy && !dz) continue;
        const Vec3 d(dx, dy, dz);
        const double e = Vec3(tree.grid.spacing[0] * dx, tree.grid.spacing[1] * dy, tree.grid.spacing[2] * dz).norm();
        const double n = ball_norm(d);
        inner = std::min(inner, e / n), outer = std::max(outer, e / n);
      }
  // Exact integer path costs of an anisotropic mask may exceed its real norm: a margin there.
  const bool exact = tree.metric.kind == MetricKind::euclidean || tree.metric.weights.is345();
  kappa_ = inner * (exact ? 0.999 : 0.95);
  const std::size_t n = tree.nodes.size();
  centre_.resize(n);
  radius_.resize(n);
  std::vector<double> out(n);
  double mean = 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t i = 0; i < n; ++i) {
    centre_[i] = tree.grid.index_to_world(tree.nodes[i].position);
    radius_[i] = kappa_ * tree.nodes[i].dt;
    out[i] = outer * 1.02 * tree.nodes[i].dt + 1e-9;
    mean += out[i];
    lo = lo.cwiseMin(centre_[i] - Vec3::Constant(out[i]));
    hi = hi.cwiseMax(centre_[i] + Vec3::Constant(out[i]));
  }
  if (n == 0) return;
  mean /= double(n);
  const double smax = std::max({tree.grid.spacing[0], tree.grid.spacing[1], tree.grid.spacing[2]});
  cell_ = std::max(2 * smax, mean);
  // At most ~4M cells: a coarser hash for huge trees.
  for (;;) {
    for (int a = 0; a < 3; ++a) n_[a] = std::max(1, int(std::ceil((hi[a] - lo[a]) / cell_)));
    if (double(n_[0]) * n_[1] * n_[2] <= 4e6) break;
    cell_ *= 1.5;
  }
  lo_ = lo;
  cells_.clear();  // sparse: a long thin tree fills a sliver of its box
  for (std::size_t i = 0; i < n; ++i) {
    Index3 a, b;
    for (int k = 0; k < 3; ++k) {
      a[k] = std::clamp(int(std::floor((centre_[i][k] - out[i] - lo_[k]) / cell_)), 0, n_[k] - 1);
      b[k] = std::clamp(int(std::floor((centre_[i][k] + out[i] - lo_[k]) / cell_)), 0, n_[k] - 1);
    }
    for (int z = a[2]; z <= b[2]; ++z)
      for (int y = a[1]; y <= b[1]; ++y)
        for (int x = a[0]; x <= b[0]; ++x)
          cells_[std::size_t(x) + std::size_t(n_[0]) * (std::size_t(y) + std::size_t(n_[1]) * z)].push_back(int(i));
  }
}

const std::vector<int>* BallSet::cell_at(const Vec3& w) const {
  if (cells_.empty()) return nullptr;
  Index3 c;
  for (int k = 0; k < 3; ++k) {
    const double f = std::floor((w[k] - lo_[k]) / cell_);
    if (!(f >= 0 && f < n_[k])) return nullptr;
    c[k] = int(f);
  }
  const auto it = cells_.find(std::size_t(c[0]) + std::size_t(n_[0]) * (std::size_t(c[1]) + std::size_t(n_[1]) * c[2]));
  return it == cells_.end() ? nullptr : &it->second;
}

bool BallSet::covered(const Vec3& w, const std::function<bool(int)>& use) const {
  if (const auto* cell = cell_at(w))
    for (int i : *cell)
      if (use(i) && (w - centre_[std::size_t(i)]).norm() < radius_[std::size_t(i)]) return true;
  return false;
}

double BallSet::clearance(const Vec3& w) const {
  double best = -std::numeric_limits<double>::infinity();
  if (const auto* cell = cell_at(w))
    for (int i : *cell) best = std::max(best, radius_[std::size_t(i)] - (w - centre_[std::size_t(i)]).norm());
  return best;
}

bool BallSet::in_ball(int node, const Index3& v) const {
  const TreeNode& nd = tree_.nodes[std::size_t(node)];
  const Vec3 d = Vec3(v[0], v[1], v[2]) - nd.position;
  return ball_norm(d) < nd.dt;
}

bool BallSet::voxel_inside(const Vec3& index) const {
  const Index3 v{int(std::lround(index.x())), int(std::lround(index.y())), int(std::lround(index.z()))};
  for (int a = 0; a < 3; ++a)
    if (v[a] < 0 || v[a] >= tree_.grid.dims[a]) return false;
  const auto* cell = cell_at(tree_.grid.index_to_world(Vec3(v[0], v[1], v[2])));
  if (!cell) return false;
  for (int i : *cell)
    if (in_ball(i, v)) return true;
  return false;
}

Index3 BallSet::nearest_inside_voxel(const Vec3& index) const {
  const Vec3 w = tree_.grid.index_to_world(index);
  // The ball whose surface is nearest, then the voxel of its segment towards the point that is
  // still inside it; the node's own voxel always is.
  int best = -1;
  double gap = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < centre_.size(); ++i) {
    const double g = (w - centre_[i]).norm() - radius_[i];
    if (g < gap) gap = g, best = int(i);
  }
  if (best < 0) return {0, 0, 0};
  const TreeNode& nd = tree_.nodes[std::size_t(best)];
  Index3 found{int(std::lround(nd.position.x())), int(std::lround(nd.position.y())), int(std::lround(nd.position.z()))};
  double found_d = std::numeric_limits<double>::infinity();
  for (int s = 0; s <= 64; ++s) {
    const Vec3 q = nd.position + (index - nd.position) * (s / 64.0);
    const Index3 v{int(std::lround(q.x())), int(std::lround(q.y())), int(std::lround(q.z()))};
    bool in = true;
    for (int a = 0; a < 3; ++a) in &= v[a] >= 0 && v[a] < tree_.grid.dims[a];
    if (!in || !in_ball(best, v)) continue;
    const double d = (Vec3(v[0], v[1], v[2]) - index).norm();
    if (d < found_d) found_d = d, found = v;
  }
  return found;
}

std::vector<int> tree_path(const SkeletonTree& t, int a, int b) {
  const int n = int(t.nodes.size());
  if (a < 0 || a >= n || b < 0 || b >= n) throw InvalidArgument("tree path: node id out of range");
  auto depth = [&](int v) {
    int d = 0;
    for (int p = v; t.nodes[std::size_t(p)].parent >= 0; p = t.nodes[std::size_t(p)].parent) ++d;
    return d;
  };
  std::vector<int> up_a{a}, up_b{b};
  int x = a, y = b, dx = depth(a), dy = depth(b);
  while (dx > dy) x = t.nodes[std::size_t(x)].parent, up_a.push_back(x), --dx;
  while (dy > dx) y = t.nodes[std::size_t(y)].parent, up_b.push_back(y), --dy;
  while (x != y) {
    const int px = t.nodes[std::size_t(x)].parent, py = t.nodes[std::size_t(y)].parent;
    if (px < 0 || py < 0)
      throw InvalidArgument("nodes " + std::to_string(a) + " and " + std::to_string(b) +
                            " lie in different components of the tree (it is a forest of " +
                            std::to_string(t.components()) + "): no path joins them");
    x = px, y = py;
    up_a.push_back(x), up_b.push_back(y);
  }
  up_b.pop_back();  // the common ancestor is in up_a already
  up_a.insert(up_a.end(), up_b.rbegin(), up_b.rend());
  return up_a;
}

std::vector<char> pruned_tree_nodes(const SkeletonTree& t) {
  std::vector<char> keep(t.nodes.size(), 0);
  if (t.nodes.empty()) return keep;
  const Armature arm = build_armature(t);
  for (const Joint& j : arm.joints) {
    keep[std::size_t(j.node)] = 1;
    if (j.parent < 0) continue;
    const int head = arm.joints[std::size_t(j.parent)].node;
    for (int v = j.node; v >= 0 && v != head; v = t.nodes[std::size_t(v)].parent) keep[std::size_t(v)] = 1;
  }
  // Covered leaves: a leaf chain whose tip lies inside the ball of a kept node off the chain
  // runs inside a tube another chain already follows (a skeleton two voxels thick, where a
  // tube's axis falls between voxel centres). The shortest such chain goes first, until every
  // leaf reaches out of the others' balls.
  const auto adj = t.adjacency();
  const BallSet balls(t);
  std::vector<int> deg(t.nodes.size(), 0);
  for (std::size_t u = 0; u < t.nodes.size(); ++u)
    if (keep[u])
      for (int v : adj[u]) deg[u] += keep[std::size_t(v)];
  std::vector<char> on_chain(t.nodes.size(), 0);
  for (;;) {
    std::vector<int> best_chain;
    double best_len = std::numeric_limits<double>::infinity();
    for (std::size_t tip = 0; tip < t.nodes.size(); ++tip) {
      if (!keep[tip] || deg[tip] != 1) continue;
      std::vector<int> chain{int(tip)};
      double len = 0;
      int prev = -1, u = int(tip);
      for (;;) {
        int next = -1;
        for (int v : adj[std::size_t(u)])
          if (keep[std::size_t(v)] && v != prev) next = v;
        if (next < 0) break;
        len += (balls.centre(next) - balls.centre(u)).norm();
        if (deg[std::size_t(next)] != 2) break;  // the junction (or the other end) stays
        chain.push_back(next);
        prev = u, u = next;
      }
      if (len >= best_len) continue;
      if (deg[std::size_t(u)] <= 1 && chain.size() + 1 >= std::size_t(std::count(keep.begin(), keep.end(), 1))) continue;
      for (int v : chain) on_chain[std::size_t(v)] = 1;
      const bool covered = balls.covered(balls.centre(int(tip)), [&](int v) { return keep[std::size_t(v)] && !on_chain[std::size_t(v)]; });
      for (int v : chain) on_chain[std::size_t(v)] = 0;
      if (covered) best_len = len, best_chain = std::move(chain);
    }
    if (best_chain.empty()) break;
    for (int v : best_chain) {
      keep[std::size_t(v)] = 0;
      for (int w : adj[std::size_t(v)])
        if (keep[std::size_t(w)]) --deg[std::size_t(w)];
    }
  }
  return keep;
}

namespace {

// Farthest kept node from `from` by arc length along kept edges (and its distance).
std::pair<int, double> farthest(const SkeletonTree& t, const std::vector<std::vector<int>>& adj,
                                const std::vector<char>& keep, int from, std::vector<double>& dist) {
  std::fill(dist.begin(), dist.end(), -1.0);
  std::vector<int> stack{from};
  dist[std::size_t(from)] = 0;
  std::pair<int, double> best{from, 0};
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    for (int v : adj[std::size_t(u)]) {
      if (!keep[std::size_t(v)] || dist[std::size_t(v)] >= 0) continue;
      const Vec3 d = t.grid.index_to_world(t.nodes[std::size_t(v)].position) - t.grid.index_to_world(t.nodes[std::size_t(u)].position);
      dist[std::size_t(v)] = dist[std::size_t(u)] + d.norm();
      if (dist[std::size_t(v)] > best.second || (dist[std::size_t(v)] == best.second && v < best.first))
        best = {v, dist[std::size_t(v)]};
      stack.push_back(v);
    }
  }
  return best;
}

}  // namespace

std::array<int, 2> longest_path_ends(const SkeletonTree& t) {
  if (t.nodes.empty()) throw InvalidArgument("the tree has no nodes");
  const auto keep = pruned_tree_nodes(t);
  const auto adj = t.adjacency();
  std::vector<double> dist(t.nodes.size());
  std::array<int, 2> best{t.roots[0], t.roots[0]};
  double best_len = -1;
  for (int r : t.roots) {
    const int a = farthest(t, adj, keep, r, dist).first;
    const auto [b, len] = farthest(t, adj, keep, a, dist);
    if (len > best_len) best_len = len, best = {a, b};
  }
  auto [a, b] = best;
  // Thin tails: where the tube ends, the skeleton runs out to the rim in a chain of small balls.
  // The ends move inwards past nodes of less than 3/4 of the path's median radius.
  if (a != b) {
    const auto path = tree_path(t, a, b);
    std::vector<double> r;
    for (int v : path) r.push_back(t.nodes[std::size_t(v)].dt);
    std::vector<double> sorted = r;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double half = 0.75 * sorted[sorted.size() / 2];
    std::size_t i = 0, j = path.size() - 1;
    while (i + 1 < j && r[i] < half) ++i;
    while (j > i + 1 && r[j] < half) --j;
    a = path[i], b = path[j];
  }
  const double ra = t.nodes[std::size_t(a)].dt, rb = t.nodes[std::size_t(b)].dt;
  if (rb > ra || (rb == ra && b < a)) std::swap(a, b);
  return {a, b};
}

int node_at(const SkeletonTree& t, const BallSet& balls, const Vec3& index, bool world_units) {
  const Vec3 w = t.grid.index_to_world(index);
  const std::string shown = world_units ? fmt3(w) + " mm" : fmt3(index);
  auto nearest = [&] {
    const Index3 v = balls.nearest_inside_voxel(index);
    const Vec3 vi(v[0], v[1], v[2]);
    return "; the nearest object voxel is " + (world_units ? fmt3(t.grid.index_to_world(vi)) + " mm" : fmt3(vi));
  };
  for (int a = 0; a < 3; ++a)
    if (!(index[a] >= -0.5 && index[a] <= t.grid.dims[a] - 0.5)) {
      const auto& d = t.grid.dims;
      throw InvalidArgument("point " + shown + " is outside the grid (" + std::to_string(d[0]) + "x" +
                            std::to_string(d[1]) + "x" + std::to_string(d[2]) + " voxels)" + nearest());
    }
  if (!balls.voxel_inside(index)) throw InvalidArgument("point " + shown + " is outside the object" + nearest());
  int best = -1;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const double d = (t.grid.index_to_world(t.nodes[i].position) - w).squaredNorm();
    if (d < bd) bd = d, best = int(i);
  }
  return best;
}

Vec3 default_up(const Vec3& t) {
  for (const Vec3& a : {Vec3(0, 0, 1), Vec3(0, -1, 0), Vec3(1, 0, 0)})
    if (std::abs(a.dot(t)) < std::cos(25.0 * M_PI / 180)) return (a - a.dot(t) * t).normalized();
  return Vec3(1, 0, 0);
}

std::vector<Vec3> rotation_minimising_up(std::span<const Vec3> x, std::span<const Vec3> t, const Vec3& up0) {
  std::vector<Vec3> r(x.size());
  if (x.empty()) return r;
  Vec3 u = up0 - up0.dot(t[0]) * t[0];
  r[0] = u.norm() > 1e-9 ? u.normalized() : default_up(t[0]);
  for (std::size_t i = 0; i + 1 < x.size(); ++i) {
    // Double reflection: reflect (r, t) in the bisector plane of x_i x_{i+1}, then in the plane
    // that maps the reflected tangent onto t_{i+1}.
    const Vec3 v1 = x[i + 1] - x[i];
    const double c1 = v1.dot(v1);
    Vec3 rl = r[i], tl = t[i];
    if (c1 > 1e-18) rl -= (2 / c1) * v1.dot(r[i]) * v1, tl -= (2 / c1) * v1.dot(t[i]) * v1;
    const Vec3 v2 = t[i + 1] - tl;
    const double c2 = v2.dot(v2);
    Vec3 rn = c2 > 1e-18 ? Vec3(rl - (2 / c2) * v2.dot(rl) * v2) : rl;
    rn -= rn.dot(t[i + 1]) * t[i + 1];  // rounding: keep it orthonormal
    r[i + 1] = rn.norm() > 1e-9 ? rn.normalized() : default_up(t[i + 1]);
  }
  return r;
}

namespace {

// Points along a line with their radii (mm) and, once computed, their arc length (mm).
struct LinePoints {
  std::vector<Vec3> p;
  std::vector<double> r, s;
};

// 1. The node polyline, world mm (coincident posed nodes once; a path of zero length twice).
LinePoints node_polyline(const SkeletonTree& t, std::span<const int> nodes) {
  const double mm_per_unit = t.metric.unit_mm(t.grid);
  LinePoints n;
  for (int id : nodes) {
    const Vec3 w = t.grid.index_to_world(t.nodes[std::size_t(id)].position);
    if (!n.p.empty() && (w - n.p.back()).norm() < 1e-9) continue;  // coincident posed nodes
    n.p.push_back(w);
    n.r.push_back(t.nodes[std::size_t(id)].dt * mm_per_unit);
  }
  if (n.p.size() < 2) {  // every node at one place: a path of zero length
    n.p.push_back(n.p.back());
    n.r.push_back(n.r.back());
  }
  return n;
}

// 2. Densified every h mm, with arc lengths.
LinePoints densified(const LinePoints& n, double h) {
  LinePoints d;
  for (std::size_t i = 0; i + 1 < n.p.size(); ++i) {
    const double len = (n.p[i + 1] - n.p[i]).norm();
    const int k = std::max(1, int(std::ceil(len / h)));
    for (int j = 0; j < k; ++j) {
      const double f = double(j) / k;
      d.p.push_back(n.p[i] + f * (n.p[i + 1] - n.p[i]));
      d.r.push_back(n.r[i] + f * (n.r[i + 1] - n.r[i]));
    }
  }
  d.p.push_back(n.p.back());
  d.r.push_back(n.r.back());
  d.s.resize(d.p.size());
  d.s[0] = 0;
  for (std::size_t i = 1; i < d.p.size(); ++i) d.s[i] = d.s[i - 1] + (d.p[i] - d.p[i - 1]).norm();
  return d;
}

// Gaussian smoothing over arc length (sigma = smoothing x the local radius). Beyond the ends the
// polyline is continued by point reflection (2 P_end - P), which keeps both ends exactly where
// they are and a straight stretch straight up to its end. Arc lengths are not recomputed.
LinePoints smoothed(const LinePoints& raw, double smoothing, double h) {
  LinePoints sm{raw.p, raw.r, {}};
  const std::size_t N = raw.p.size();
  const double L = raw.s.back();
  auto value = [&](long j, Vec3& p, double& r, double& at) {
    if (j < 0) {
      const std::size_t q = std::size_t(std::min<long>(-j, long(N) - 1));
      p = 2 * raw.p[0] - raw.p[q], r = raw.r[q], at = -raw.s[q];
    } else if (j >= long(N)) {
      const std::size_t q = std::size_t(std::max<long>(2 * (long(N) - 1) - j, 0));
      p = 2 * raw.p[N - 1] - raw.p[q], r = raw.r[q], at = 2 * L - raw.s[q];
    } else {
      p = raw.p[std::size_t(j)], r = raw.r[std::size_t(j)], at = raw.s[std::size_t(j)];
    }
  };
  if (smoothing <= 0) return sm;
  for (std::size_t i = 1; i + 1 < N; ++i) {
    const double sigma = smoothing * raw.r[i];
    if (sigma < h / 2) continue;
    Vec3 acc = Vec3::Zero(), p;
    double ar = 0, wsum = 0, r, at;
    for (long j = long(i);; --j) {
      value(j, p, r, at);
      if (raw.s[i] - at > 3 * sigma || j < -long(N)) break;
      const double d = (raw.s[i] - at) / sigma, wgt = std::exp(-0.5 * d * d);
      acc += wgt * p, ar += wgt * r, wsum += wgt;
    }
    for (long j = long(i) + 1;; ++j) {
      value(j, p, r, at);
      if (at - raw.s[i] > 3 * sigma || j > 2 * long(N)) break;
      const double d = (at - raw.s[i]) / sigma, wgt = std::exp(-0.5 * d * d);
      acc += wgt * p, ar += wgt * r, wsum += wgt;
    }
    sm.p[i] = acc / wsum, sm.r[i] = ar / wsum;
  }
  return sm;
}

// 3. Clearance: a smoothed point too close to the wall is pulled back towards the node polyline
// (bisection). Where the polyline itself runs outside the balls (a sparse skeleton: consecutive
// nodes further apart than their radii), the balls say nothing about the wall and the polyline
// between two nodes of the tube is kept. Returns the points moved; sets sm's arc lengths.
std::size_t keep_clearance(const BallSet& balls, const LinePoints& raw, LinePoints& sm, double clearance) {
  std::size_t adjusted = 0;
  for (std::size_t i = 0; i < sm.p.size(); ++i) {
    const double need = clearance * sm.r[i];
    if (balls.clearance(sm.p[i]) >= need) continue;
    ++adjusted;
    if (balls.clearance(raw.p[i]) < need) {
      sm.p[i] = raw.p[i];
      continue;
    }
    double lo = 0, hi = 1;  // fraction of the way from raw to smoothed
    for (int it = 0; it < 20; ++it) {
      const double mid = 0.5 * (lo + hi);
      (balls.clearance(raw.p[i] + mid * (sm.p[i] - raw.p[i])) >= need ? lo : hi) = mid;
    }
    sm.p[i] = raw.p[i] + lo * (sm.p[i] - raw.p[i]);
  }
  sm.s.assign(sm.p.size(), 0.0);
  for (std::size_t i = 1; i < sm.p.size(); ++i) sm.s[i] = sm.s[i - 1] + (sm.p[i] - sm.p[i - 1]).norm();
  return adjusted;
}

// 4. Resampled every step mm; the last sample on the end node.
LinePoints resampled(const LinePoints& sm, double step) {
  const double Ls = sm.s.back();
  const int m = std::max(1, int(std::ceil(Ls / step - 1e-9)));
  LinePoints x;
  std::size_t j = 0;
  for (int k = 0; k <= m; ++k) {
    const double at = k == m ? Ls : k * step;
    while (j + 2 < sm.s.size() && sm.s[j + 1] < at) ++j;
    const double span = sm.s[j + 1] - sm.s[j];
    const double f = span > 0 ? std::clamp((at - sm.s[j]) / span, 0.0, 1.0) : 0.0;
    x.p.push_back(sm.p[j] + f * (sm.p[j + 1] - sm.p[j]));
    x.r.push_back(sm.r[j] + f * (sm.r[j + 1] - sm.r[j]));
    x.s.push_back(at);
  }
  if (Ls == 0) x.p.resize(1), x.r.resize(1), x.s.resize(1);
  return x;
}

// Tangents: central differences over +-half the local radius (at least one sample), so the frame
// follows the tube rather than the voxel-scale wobble left in the samples.
std::vector<Vec3> tangents(const LinePoints& x, double step) {
  const auto& X = x.p;
  std::vector<Vec3> T(X.size());
  for (std::size_t k = 0; k < X.size(); ++k) {
    const std::size_t w = std::max<std::size_t>(1, std::size_t(std::lround(0.5 * x.r[k] / step)));
    const Vec3 d = X[std::min(k + w, X.size() - 1)] - X[k > w ? k - w : 0];
    T[k] = d.norm() > 1e-12 ? d.normalized() : (k > 0 ? T[k - 1] : Vec3(0, 0, -1));
  }
  if (X.size() >= 2 && (X.back() - X.front()).norm() > 0 && T[0] == Vec3(0, 0, -1)) T[0] = (X[1] - X[0]).normalized();
  return T;
}

// The samples and the line's figures (lengths, radii, curvature, largest turn of the up vector).
void fill_samples(Centerline& c, const Geometry& grid, const LinePoints& x, const std::vector<Vec3>& T,
                  const std::vector<Vec3>& U) {
  const auto& X = x.p;
  c.samples.resize(X.size());
  double rsum = 0, ksum = 0;
  c.min_radius_mm = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < X.size(); ++k) {
    PathSample& p = c.samples[k];
    p.world = X[k], p.index = grid.world_to_index(X[k]), p.radius_mm = x.r[k], p.s_mm = x.s[k];
    p.forward = T[k], p.up = U[k];
    rsum += x.r[k];
    c.min_radius_mm = std::min(c.min_radius_mm, x.r[k]);
    c.max_radius_mm = std::max(c.max_radius_mm, x.r[k]);
    if (k > 0) {
      const double ds = x.s[k] - x.s[k - 1];
      if (ds > 0) ksum += (T[k] - T[k - 1]).norm() / ds;
      c.max_turn_deg = std::max(c.max_turn_deg, std::acos(std::clamp(U[k].dot(U[k - 1]), -1.0, 1.0)) * 180 / M_PI);
    }
  }
  c.chord_mm = (X.back() - X.front()).norm();
  c.mean_radius_mm = rsum / double(X.size());
  c.mean_curvature = X.size() > 1 ? ksum / double(X.size() - 1) : 0;
}

}  // namespace

Centerline centerline(const SkeletonTree& t, const BallSet& balls, std::span<const int> nodes, const PathOptions& opt,
                      const std::optional<Vec3>& initial_up) {
  opt.validate();
  if (nodes.size() < 2) throw InvalidArgument("a centreline needs at least two nodes");
  Centerline c;
  c.nodes.assign(nodes.begin(), nodes.end());
  const double smin = std::min({t.grid.spacing[0], t.grid.spacing[1], t.grid.spacing[2]});
  const double h = std::min(opt.step, smin) / 2;
  const LinePoints raw = densified(node_polyline(t, nodes), h);
  LinePoints sm = smoothed(raw, opt.smoothing, h);
  c.adjusted = keep_clearance(balls, raw, sm, opt.clearance);
  const LinePoints x = resampled(sm, opt.step);
  // Samples whose voxel no ball holds: where the skeleton is sparser than its radii.
  for (const Vec3& p : x.p) c.outside_balls += !balls.voxel_inside(t.grid.world_to_index(p));
  // The frame: tangents, then the rotation-minimising up vectors.
  const std::vector<Vec3> T = tangents(x, opt.step);
  const Vec3 up0 = initial_up ? *initial_up : default_up(T[0]);
  const auto U = rotation_minimising_up(x.p, T, up0);
  fill_samples(c, t.grid, x, T, U);
  c.length_mm = sm.s.back();
  return c;
}

Centerline path_between(const SkeletonTree& t, int a, int b, const PathOptions& opt) {
  opt.validate();
  if (a == b) throw InvalidArgument("the two points are nearest to the same tree node (" + std::to_string(a) + "): no path between them");
  const auto nodes = tree_path(t, a, b);
  const BallSet balls(t);
  return centerline(t, balls, nodes, opt);
}

}  // namespace voxrig
