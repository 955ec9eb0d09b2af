// The centreline tree (see centerline_tree.hpp).
#include "voxrig/path/centerline_tree.hpp"

#include <algorithm>
#include <cmath>

#include "voxrig/core/error.hpp"
#include <limits>
#include <queue>

namespace voxrig {

void CenterlineTreeOptions::validate() const {
  if (!(significance >= 0) || !std::isfinite(significance))
    throw InvalidArgument("the centreline's significance must be a number >= 0");
  if (!(step > 0) || !std::isfinite(step)) throw InvalidArgument("the centreline's step must be > 0 (in radii)");
}

namespace {

// Significance pruning of leaf branches (see the header). A branch's reach is measured against
// every ball of the rest of the tree, not only the one it leaves from: the many parallel strands
// that a spanning tree runs through a thick skeleton lie inside their neighbours' balls and
// reach nowhere, while a limb's far end lies outside every other ball.
struct Pruner {
  const SkeletonTree& t;
  const std::vector<int>& start;
  const std::vector<int>& adj;
  double threshold;
  std::vector<Vec3> w;      // world mm
  std::vector<double> r;    // mm
  std::vector<char> pruned, in_chain;
  std::vector<int> deg;     // unpruned neighbours
  double voxel = 1;
  // Nodes filed by radius in tiers: tier k holds radii up to 2^k x 2 voxels, in a bucket grid of
  // twice that cell size, so that a query looks as far as each tier's largest ball can matter and no
  // farther (a few thick balls, somata, would otherwise widen every query).
  // Each tier's buckets are a dense grid over its own nodes' cells (start/items, as CSR): a query
  // clamps its range to the grid and reads a bucket without hashing. Where that grid would be far
  // larger than the tier, its cells are doubled (a bucket holds more; a query reads the same balls).
  struct Tier {
    double cell = 1, rmax = 0;  // the radius class (cell / 2 the largest radius) and its largest radius
    double grid = 1;            // the bucket side
    int lo[3] = {0, 0, 0}, dims[3] = {0, 0, 0};
    std::vector<int> start, items;
    bool empty() const { return items.empty(); }
    std::pair<const int*, const int*> bucket(int i, int j, int k) const {
      const std::size_t c = std::size_t(i - lo[0]) + std::size_t(dims[0]) * (std::size_t(j - lo[1]) + std::size_t(dims[1]) * std::size_t(k - lo[2]));
      return {items.data() + start[c], items.data() + start[c + 1]};
    }
  };
  std::vector<Tier> tiers;

  Pruner(const SkeletonTree& tree, const std::vector<int>& s, const std::vector<int>& a, double th)
      : t(tree), start(s), adj(a), threshold(th) {
    const std::size_t n = tree.nodes.size();
    const double u = tree.metric.unit_mm(tree.grid);
    voxel = std::max({tree.grid.spacing[0], tree.grid.spacing[1], tree.grid.spacing[2]});
    w.resize(n), r.resize(n), pruned.assign(n, 0), in_chain.assign(n, 0), deg.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      w[i] = tree.grid.index_to_world(tree.nodes[i].position);
      r[i] = tree.nodes[i].dt * u;
      deg[i] = start[i + 1] - start[i];
      std::size_t k = 0;
      while (r[i] > 2 * voxel * std::ldexp(1.0, int(k))) ++k;
      if (tiers.size() <= k) tiers.resize(k + 1);
      for (std::size_t j = 0; j < tiers.size(); ++j) tiers[j].cell = 4 * voxel * std::ldexp(1.0, int(j));
      tiers[k].rmax = std::max(tiers[k].rmax, r[i]);
    }
    std::vector<std::vector<int>> members(tiers.size());
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t k = 0;
      while (r[i] > tiers[k].cell / 2) ++k;
      members[k].push_back(int(i));
    }
    for (std::size_t k = 0; k < tiers.size(); ++k) file(tiers[k], members[k]);
  }
  static int cell_of(double x, double g) { return int(std::floor(x / g)); }
  void file(Tier& tier, const std::vector<int>& m) const {
    if (m.empty()) return;
    tier.grid = tier.cell;
    double cells = 0;
    while (true) {
      int hi[3];
      for (int a = 0; a < 3; ++a) tier.lo[a] = std::numeric_limits<int>::max(), hi[a] = std::numeric_limits<int>::min();
      for (const int i : m)
        for (int a = 0; a < 3; ++a) {
          const int c = cell_of(w[std::size_t(i)][a], tier.grid);
          tier.lo[a] = std::min(tier.lo[a], c), hi[a] = std::max(hi[a], c);
        }
      cells = 1;
      for (int a = 0; a < 3; ++a) tier.dims[a] = hi[a] - tier.lo[a] + 1, cells *= tier.dims[a];
      if (cells <= 32.0 * double(m.size()) + 65536) break;
      tier.grid *= 2;
    }
    tier.start.assign(std::size_t(cells) + 1, 0);
    tier.items.resize(m.size());
    std::vector<std::size_t> at(m.size());
    for (std::size_t t = 0; t < m.size(); ++t) {
      const Vec3& x = w[std::size_t(m[t])];
      at[t] = std::size_t(cell_of(x.x(), tier.grid) - tier.lo[0]) +
              std::size_t(tier.dims[0]) * (std::size_t(cell_of(x.y(), tier.grid) - tier.lo[1]) +
                                           std::size_t(tier.dims[1]) * std::size_t(cell_of(x.z(), tier.grid) - tier.lo[2]));
      ++tier.start[at[t] + 1];
    }
    for (std::size_t c = 0; c + 1 < tier.start.size(); ++c) tier.start[c + 1] += tier.start[c];
    std::vector<int> fill(tier.start.begin(), tier.start.end() - 1);
    for (std::size_t t = 0; t < m.size(); ++t) tier.items[std::size_t(fill[at[t]]++)] = m[t];  // stable: index order
  }
  // The least distance node p's ball reaches beyond another ball of the tree outside the chain,
  // |p - q| + r_p - r_q, looking no farther than `cap` (returned when nothing is nearer) and
  // stopping once at or below `enough` (the chain's reach so far: p cannot raise it).
  double excess(int p, double cap, double enough) const {
    const Vec3& x = w[std::size_t(p)];
    const double rp = r[std::size_t(p)];
    double best = cap;
    auto scan = [&](std::pair<const int*, const int*> bucket) {
      for (const int* it = bucket.first; it != bucket.second; ++it) {
        const int q = *it;
        if (pruned[std::size_t(q)] || in_chain[std::size_t(q)]) continue;
        const double lim = best + r[std::size_t(q)] - rp;  // q matters only nearer than this
        if (lim <= 0) continue;
        const double d2 = (w[std::size_t(q)] - x).squaredNorm();
        if (d2 >= lim * lim) continue;
        best = std::sqrt(d2) + rp - r[std::size_t(q)];
        if (best <= enough) return true;
      }
      return false;
    };
    for (const Tier& tier : tiers) {
      if (tier.empty()) continue;
      const double c = tier.grid;
      const int ci = cell_of(x.x(), c), cj = cell_of(x.y(), c), ck = cell_of(x.z(), c);
      auto inside = [&](int i, int j, int k) {
        return i >= tier.lo[0] && j >= tier.lo[1] && k >= tier.lo[2] && i < tier.lo[0] + tier.dims[0] &&
               j < tier.lo[1] + tier.dims[1] && k < tier.lo[2] + tier.dims[2];
      };
      // p's own cell first: its nearest balls are there, and often settle it.
      if (inside(ci, cj, ck) && scan(tier.bucket(ci, cj, ck))) return best;
      const double reach = best + tier.rmax - rp;  // |p - q| < best + r_q - r_p
      if (reach <= 0) continue;
      const int i0 = std::max(tier.lo[0], cell_of(x.x() - reach, c)), i1 = std::min(tier.lo[0] + tier.dims[0] - 1, cell_of(x.x() + reach, c));
      const int j0 = std::max(tier.lo[1], cell_of(x.y() - reach, c)), j1 = std::min(tier.lo[1] + tier.dims[1] - 1, cell_of(x.y() + reach, c));
      const int k0 = std::max(tier.lo[2], cell_of(x.z() - reach, c)), k1 = std::min(tier.lo[2] + tier.dims[2] - 1, cell_of(x.z() + reach, c));
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i) {
            if (i == ci && j == cj && k == ck) continue;
            if (scan(tier.bucket(i, j, k))) return best;
          }
    }
    return best;
  }
  // The leaf chain from end e (e first) and the node it leaves from; false when it runs into
  // another end (a piece that is one chain).
  bool chain(int e, std::vector<int>& nodes, int& base) const {
    nodes.clear();
    int prev = -1, u = e;
    while (true) {
      nodes.push_back(u);
      int next = -1;
      for (int k = start[std::size_t(u)]; k < start[std::size_t(u) + 1]; ++k) {
        const int v = adj[std::size_t(k)];
        if (!pruned[std::size_t(v)] && v != prev) next = v;
      }
      if (next < 0) return false;
      prev = u, u = next;
      if (deg[std::size_t(u)] != 2) {
        base = u;
        return deg[std::size_t(u)] >= 3;
      }
    }
  }
  // The chain's reach beyond the rest of the tree over the radius of its base (at least 2
  // voxels); 0 when it reaches less than the base's radius plus 3 voxels out, as its far end
  // then lies within twice a ball's radius plus 3 voxels of the rest.
  double significance(const std::vector<int>& nodes, int base) {
    const double rb = std::max(r[std::size_t(base)], 2 * voxel);
    const double floor_mm = r[std::size_t(base)] + 3 * voxel;
    const double cap = std::max(threshold * rb, floor_mm);  // at or beyond this, significant either way
    for (int p : nodes) in_chain[std::size_t(p)] = 1;
    double reach = 0;
    for (int p : nodes) {
      reach = std::max(reach, excess(p, cap, reach));
      if (reach >= cap) break;
    }
    for (int p : nodes) in_chain[std::size_t(p)] = 0;
    if (reach < floor_mm) return 0;
    return reach / rb;
  }
  std::size_t run(Progress& progress) {
    using Item = std::pair<double, int>;  // significance, end node
    std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
    std::vector<int> nodes;
    int base = -1;
    auto push = [&](int e) {
      if (chain(e, nodes, base)) heap.push({significance(nodes, base), e});
    };
    const int n = int(t.nodes.size());
    for (int i = 0; i < n; ++i)
      if (deg[std::size_t(i)] == 1) push(i);
    std::size_t out = 0, steps = 0;
    while (!heap.empty()) {
      if ((++steps & 1023) == 0) progress.check();
      const auto [sig, e] = heap.top();
      if (sig >= threshold) break;
      heap.pop();
      if (pruned[std::size_t(e)] || deg[std::size_t(e)] != 1 || !chain(e, nodes, base)) continue;
      const double now = significance(nodes, base);
      if (now != sig) {  // the chain grew by a merge, or its neighbours went: measured again
        heap.push({now, e});
        continue;
      }
      for (int v : nodes) pruned[std::size_t(v)] = 1;
      --deg[std::size_t(base)];
      ++out;
      if (deg[std::size_t(base)] == 2)  // no longer a fork: the chains through it merged
        for (int k = start[std::size_t(base)]; k < start[std::size_t(base) + 1]; ++k) {
          const int v = adj[std::size_t(k)];
          if (pruned[std::size_t(v)]) continue;
          int prev = base, u = v;
          while (deg[std::size_t(u)] == 2) {
            int next = -1;
            for (int q = start[std::size_t(u)]; q < start[std::size_t(u) + 1]; ++q)
              if (!pruned[std::size_t(adj[std::size_t(q)])] && adj[std::size_t(q)] != prev) next = adj[std::size_t(q)];
            prev = u, u = next;
          }
          if (deg[std::size_t(u)] == 1) push(u);
        }
    }
    return out;
  }
};

}  // namespace

SkeletonTree centerline_tree(
const SkeletonTree& tree, const std::vector<int>& piece, const CenterlineTreeOptions& opt,
                             CenterlineTreeStats* stats, Progress& progress) {
  opt.validate();
  const std::size_t n = tree.nodes.size();
  if (n == 0) throw InvalidData("the tree has no nodes");
  if (!piece.empty() && piece.size() != n) throw InvalidArgument("one piece id per tree node");
  // 1. Edges between pieces are cut.
  std::vector<char> cut(n, 0);
  if (!piece.empty())
    for (std::size_t i = 0; i < n; ++i) {
      const int p = tree.nodes[i].parent;
      cut[i] = p >= 0 && piece[i] != piece[std::size_t(p)];
    }
  // The forest less the cut edges, undirected.
  std::vector<int> start(n + 1, 0), adj;
  auto linked = [&](std::size_t i) { return tree.nodes[i].parent >= 0 && !cut[i]; };
  for (std::size_t i = 0; i < n; ++i)
    if (linked(i)) ++start[i + 1], ++start[std::size_t(tree.nodes[i].parent) + 1];
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  adj.resize(std::size_t(start[n]));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (linked(i)) {
        const int p = tree.nodes[i].parent;
        adj[std::size_t(fill[i]++)] = p;
        adj[std::size_t(fill[std::size_t(p)]++)] = int(i);
      }
  }
  // 2. Pruning.
  Pruner pr(tree, start, adj, opt.significance);
  const std::size_t pruned_branches = pr.run(progress);
  const std::vector<char>& pruned = pr.pruned;
  progress.check();
  const double unit = tree.metric.unit_mm(tree.grid);
  const double voxel_mm = 3 * std::min({tree.grid.spacing[0], tree.grid.spacing[1], tree.grid.spacing[2]});  // the least step
  const std::vector<Vec3>& w = pr.w;
  // 3. A root per component: the node of largest radius.
  std::vector<int> comp(n, -1), roots;
  std::vector<int> stack;
  for (std::size_t s = 0; s < n; ++s) {
    if (pruned[s] || comp[s] >= 0) continue;
    const int c = int(roots.size());
    int best = int(s);
    stack.assign(1, int(s));
    comp[s] = c;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      if (tree.nodes[std::size_t(u)].dt > tree.nodes[std::size_t(best)].dt ||
          (tree.nodes[std::size_t(u)].dt == tree.nodes[std::size_t(best)].dt && u < best))
        best = u;
      for (int k = start[std::size_t(u)]; k < start[std::size_t(u) + 1]; ++k) {
        const int v = adj[std::size_t(k)];
        if (!pruned[std::size_t(v)] && comp[std::size_t(v)] < 0) comp[std::size_t(v)] = c, stack.push_back(v);
      }
    }
    roots.push_back(best);
  }
  // 4. Resampling, depth first from each root; a node's walk state is (last kept, arc length).
  SkeletonTree out;
  static_cast<Provenance&>(out) = static_cast<const Provenance&>(tree);
  std::vector<int> new_id(n, -1);
  struct Visit {
    int node, from, kept;
    double arc;
  };
  std::vector<Visit> todo;
  for (const int r : roots) {
    todo.assign(1, {r, -1, -1, 0.0});
    while (!todo.empty()) {
      const Visit v = todo.back();
      todo.pop_back();
      const std::size_t u = std::size_t(v.node);
      const int deg = pr.deg[u];
      bool keep = v.kept < 0 || deg != 2;
      if (!keep) {
        const double r_mm = std::max(tree.nodes[std::size_t(v.kept)].dt * unit, voxel_mm);
        keep = v.arc >= opt.step * r_mm;
      }
      int kept = v.kept;
      double arc = v.arc;
      if (keep) {
        TreeNode nd = tree.nodes[u];
        nd.parent = v.kept < 0 ? -1 : new_id[std::size_t(v.kept)];
        nd.rotation = Eigen::Quaterniond::Identity();
        nd.bridge = false;
        new_id[u] = int(out.nodes.size());
        if (nd.parent < 0) out.roots.push_back(new_id[u]);
        else out.total_weight += (w[u] - w[std::size_t(v.kept)]).norm();
        out.nodes.push_back(nd);
        kept = int(u), arc = 0;
      }
      for (int k = start[u + 1]; k-- > start[u];) {
        const int c = adj[std::size_t(k)];
        if (c == v.from || pruned[std::size_t(c)]) continue;
        todo.push_back({c, int(u), kept, arc + (w[std::size_t(c)] - w[u]).norm()});
      }
    }
  }
  out.root = out.roots.empty() ? 0 : out.roots[0];
  if (stats) stats->pruned_branches = pruned_branches, stats->pieces = out.roots.size();
  return out;
}

}  // namespace voxrig
