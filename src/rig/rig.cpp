#include "voxrig/rig/rig.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>
#include <numbers>
#include <queue>
#include <string>
#include <unordered_map>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/polyline.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "rig_internal.hpp"

namespace voxrig {

void RigOptions::validate() const {
  if (!(significance >= 0) || !std::isfinite(significance))
    throw InvalidArgument("--significance must be a finite number >= 0");
  if (bones < 1) throw InvalidArgument("--bones must be at least 1 (a rig has one bone or more)");
  if (!(bend > 0) || !std::isfinite(bend)) throw InvalidArgument("--bend must be a positive number of radii");
  if (!(bend_angle >= 0 && bend_angle < 180)) throw InvalidArgument("--bend-angle must be in [0, 180) degrees");
  if (!(narrowing > 1) || !std::isfinite(narrowing)) throw InvalidArgument("the narrowing ratio must be > 1");
  if (fill_cavities < 0) throw InvalidArgument("--fill-cavities must be a number of voxels >= 0");
}

RigOptions::Denoise parse_denoise(const std::string& name) {
  if (name == "auto") return RigOptions::Denoise::automatic;
  if (name == "on") return RigOptions::Denoise::on;
  if (name == "off") return RigOptions::Denoise::off;
  throw InvalidArgument("--denoise must be auto, on or off, not '" + name + "'");
}

std::string_view to_string(RigOptions::Denoise d) {
  switch (d) {
    case RigOptions::Denoise::automatic: return "auto";
    case RigOptions::Denoise::on: return "on";
    case RigOptions::Denoise::off: return "off";
  }
  return "auto";
}

namespace rig_detail {

int Bridged::append_chain(int parent, const std::vector<Ball>& chain) {
  for (const Ball& bl : chain) {
    TreeNode bn;
    bn.voxel = {int(std::lround(bl.centre.x())), int(std::lround(bl.centre.y())), int(std::lround(bl.centre.z()))};
    bn.position = bl.centre;
    bn.dt = bl.radius;
    bn.parent = parent;
    bn.bridge = true;
    nodes.push_back(bn);
    cut.push_back(0);
    parent = int(nodes.size()) - 1;
  }
  return parent;
}

// Breadth-first renumbering from the roots (in their order), children in raster order of their
// voxels, so that parents come first, as every tree in voxrig.
void renumber(SkeletonTree& t, Bridged& b, std::vector<int>* new_ids) {
  const std::size_t n = b.nodes.size();
  std::vector<std::vector<int>> ch(n);
  for (std::size_t i = 0; i < n; ++i)
    if (b.nodes[i].parent >= 0) ch[std::size_t(b.nodes[i].parent)].push_back(int(i));
  auto raster = [&](int x, int y) {
    const Index3 &a = b.nodes[std::size_t(x)].voxel, &c = b.nodes[std::size_t(y)].voxel;
    return std::tie(a[2], a[1], a[0], x) < std::tie(c[2], c[1], c[0], y);
  };
  for (auto& c : ch) std::sort(c.begin(), c.end(), raster);
  std::vector<int> order, new_id(n, -1);
  order.reserve(n);
  for (int r : t.roots) {
    std::size_t head = order.size();
    order.push_back(r);
    new_id[std::size_t(r)] = int(order.size()) - 1;
    while (head < order.size()) {
      const int u = order[head++];
      for (int c : ch[std::size_t(u)]) {
        new_id[std::size_t(c)] = int(order.size());
        order.push_back(c);
      }
    }
  }
  if (order.size() != n) throw InvalidData("the tree's parent links do not reach every node from its roots");
  std::vector<TreeNode> nodes(n);
  std::vector<char> cut(n);
  for (std::size_t k = 0; k < n; ++k) {
    nodes[k] = b.nodes[std::size_t(order[k])];
    if (nodes[k].parent >= 0) nodes[k].parent = new_id[std::size_t(nodes[k].parent)];
    cut[k] = b.cut[std::size_t(order[k])];
  }
  t.nodes = std::move(nodes);
  for (int& r : t.roots) r = new_id[std::size_t(r)];
  t.root = t.roots.front();
  b.cut = std::move(cut);
  if (new_ids) *new_ids = std::move(new_id);
}

}  // namespace rig_detail

using rig_detail::Bridged;
using rig_detail::renumber;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

Vec3 to_vec(const Index3& v) { return Vec3(v[0], v[1], v[2]); }

// ---- 1. Bridges -----------------------------------------------------------------------------

// A 26-connected shortest path of object voxels inside the box [lo, hi], breadth-first from the
// seeds to the first voxel `goal` accepts (a seed first, that voxel last); empty when none.
template <class Goal>
std::vector<Index3> object_bfs(const Mask& m, const std::vector<Index3>& seeds, const Index3& lo, const Index3& hi,
                               const Goal& goal) {
  const int bx = hi[0] - lo[0] + 1, by = hi[1] - lo[1] + 1, bz = hi[2] - lo[2] + 1;
  const std::size_t cells = std::size_t(bx) * std::size_t(by) * std::size_t(bz);
  check_memory(checked_mul(cells, sizeof(int), "the rig's path search"), "the rig's path search through the object");
  std::vector<int> from(cells, -2);  // -2 unseen, -1 a seed
  auto id = [&](const Index3& v) {
    return std::size_t(v[0] - lo[0]) + std::size_t(bx) * (std::size_t(v[1] - lo[1]) + std::size_t(by) * std::size_t(v[2] - lo[2]));
  };
  std::deque<Index3> q;
  for (const Index3& s : seeds)
    if (from[id(s)] == -2) from[id(s)] = -1, q.push_back(s);
  std::optional<Index3> hit;
  while (!q.empty() && !hit) {
    const Index3 u = q.front();
    q.pop_front();
    for (int dz = -1; dz <= 1 && !hit; ++dz)
      for (int dy = -1; dy <= 1 && !hit; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Index3 v{u[0] + dx, u[1] + dy, u[2] + dz};
          if (v[0] < lo[0] || v[1] < lo[1] || v[2] < lo[2] || v[0] > hi[0] || v[1] > hi[1] || v[2] > hi[2]) continue;
          const std::size_t iv = id(v);
          if (from[iv] != -2 || !m(v[0], v[1], v[2])) continue;
          from[iv] = int(id(u));
          if (goal(v)) {
            hit = v;
            break;
          }
          q.push_back(v);
        }
  }
  if (!hit) return {};
  std::vector<Index3> path;
  for (std::size_t c = id(*hit);;) {
    const int k = int(c % std::size_t(bx)), rest = int(c / std::size_t(bx));
    path.push_back({lo[0] + k, lo[1] + rest % by, lo[2] + rest / by});
    if (from[c] == -1) break;
    c = std::size_t(from[c]);
  }
  std::reverse(path.begin(), path.end());
  return path;
}

std::vector<Index3> object_path(const Mask& m, const Index3& a, const Index3& b, const Index3& lo, const Index3& hi) {
  return object_bfs(m, {a}, lo, hi, [&](const Index3& v) { return v == b; });
}

bool segment_covered(const BallTest& test, const Geometry& g, const Ball& a, const Ball& b) {
  std::vector<Ball> extra;
  add_edge_fill(test, g, a, b, extra);
  return extra.empty();
}

// Bridging balls along an object path from A's voxel to B's: from the current ball, the farthest
// path voxel whose ball covers the segment between them together with the current one.
std::vector<Ball> greedy_chain(const BallTest& test, const Geometry& g, const RestObject& obj, const std::vector<Index3>& path,
                               const Ball& A, const Ball& B) {
  std::vector<Ball> chain;
  Ball cur = A;
  std::size_t at = 0;
  while (path.size() >= 2) {
    if (segment_covered(test, g, cur, B)) break;
    std::size_t pick = at + 1;
    for (std::size_t k = path.size() - 2; k > at; --k) {
      const Ball cand{to_vec(path[k]), obj.radius(path[k])};
      if (segment_covered(test, g, cur, cand)) {
        pick = k;
        break;
      }
    }
    if (pick >= path.size() - 1) break;  // next to B: adjacent voxels, covered
    cur = Ball{to_vec(path[pick]), obj.radius(path[pick])};
    chain.push_back(cur);
    at = pick;
  }
  return chain;
}

Bridged add_bridges(const SkeletonTree& t, const RestObject* obj, Progress& progress) {
  Bridged out;
  out.nodes = t.nodes;
  out.cut.assign(t.nodes.size(), 0);
  const BallTest test(t.metric, t.grid);
  const Geometry& g = t.grid;
  std::optional<ComponentMap> pieces;
  if (obj && obj->mask) pieces.emplace(*obj->mask);
  const double unit_mm = t.metric.unit_mm(g);
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    if ((i & 1023) == 0) progress.check();
    const TreeNode& n = t.nodes[i];
    if (n.parent < 0) continue;
    const TreeNode& p = t.nodes[std::size_t(n.parent)];
    const Ball A{to_vec(p.voxel), p.dt}, B{to_vec(n.voxel), n.dt};
    if (segment_covered(test, g, A, B)) continue;
    std::vector<Ball> chain;  // bridge balls from p towards n
    if (pieces) {
      const auto la = pieces->label(p.voxel), lb = pieces->label(n.voxel);
      if (!la || !lb || *la != *lb) {
        out.cut[i] = 1;
        continue;
      }
      // The shortest object path, searched in a box around the edge that grows until it holds one.
      std::vector<Index3> path;
      for (int margin = 4;; margin *= 2) {
        Index3 lo, hi;
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::max(0, std::min(p.voxel[a], n.voxel[a]) - margin);
          hi[a] = std::min(g.dims[a] - 1, std::max(p.voxel[a], n.voxel[a]) + margin);
        }
        path = object_path(*obj->mask, p.voxel, n.voxel, lo, hi);
        const bool whole = lo == Index3{0, 0, 0} && hi == Index3{g.dims[0] - 1, g.dims[1] - 1, g.dims[2] - 1};
        if (!path.empty() || whole) break;
      }
      if (path.size() < 2) {
        out.cut[i] = 1;
        continue;
      }
      chain = greedy_chain(test, g, *obj, path, A, B);
    } else {
      // A tree alone: a short gap is joined by interpolated balls, a long one is a cut.
      const double len = (g.index_to_world(B.centre) - g.index_to_world(A.centre)).norm();
      const double gap = len - (A.radius + B.radius) * unit_mm;
      if (gap > std::max(A.radius, B.radius) * unit_mm) {
        out.cut[i] = 1;
        continue;
      }
      std::vector<Ball> fill;
      add_edge_fill(test, g, A, B, fill);
      // One ball per distinct voxel, in order along the edge.
      for (const Ball& f : fill)
        if (chain.empty() || f.centre != chain.back().centre) chain.push_back(f);
    }
    out.nodes[i].parent = out.append_chain(n.parent, chain);
  }
  return out;
}

// Within one piece of the object the tree may run through another piece (the spanning tree's
// path between two parts of a U passes through a speck between them), leaving the piece's nodes
// in several groups joined only across cuts. Each such group is re-hung, by a bridge chain along
// the shortest object path, from the piece's main group (the root's, else the largest), so that
// every piece's nodes are one subtree of uncut edges.
std::size_t join_groups(const SkeletonTree& t, Bridged& b, const RestObject& obj, Progress& progress) {
  const Mask& m = *obj.mask;
  const Geometry& g = t.grid;
  const ComponentMap pieces(m);
  const std::size_t n = b.nodes.size();
  std::vector<int> up(n);
  for (std::size_t i = 0; i < n; ++i) up[i] = int(i);
  auto find = [&](int x) {
    while (up[std::size_t(x)] != x) x = up[std::size_t(x)] = up[std::size_t(up[std::size_t(x)])];
    return x;
  };
  for (std::size_t i = 0; i < n; ++i)
    if (b.nodes[i].parent >= 0 && !b.cut[i]) up[std::size_t(find(int(i)))] = find(b.nodes[i].parent);
  // Groups per piece.
  std::map<std::size_t, std::vector<int>> groups_of;  // piece -> group representatives
  std::map<int, std::vector<int>> members;
  for (std::size_t i = 0; i < n; ++i) members[find(int(i))].push_back(int(i));
  for (const auto& [rep, mem] : members)
    if (const auto l = pieces.label(b.nodes[std::size_t(mem.front())].voxel)) groups_of[*l].push_back(rep);
  const BallTest test(t.metric, g);
  std::size_t added = 0;
  const int root_group = find(t.root);
  for (auto& [piece, reps] : groups_of) {
    if (reps.size() < 2) continue;
    progress.check();
    // The main group: the root's, else the largest.
    std::sort(reps.begin(), reps.end(), [&](int a, int c) {
      if ((a == root_group) != (c == root_group)) return a == root_group;
      return members[a].size() > members[c].size() || (members[a].size() == members[c].size() && a < c);
    });
    // The search box: the piece's nodes and their balls.
    Index3 lo{g.dims[0], g.dims[1], g.dims[2]}, hi{-1, -1, -1};
    double rmax = 0;
    for (int rep : reps)
      for (int v : members[rep]) {
        const Index3& x = b.nodes[std::size_t(v)].voxel;
        for (int a = 0; a < 3; ++a) lo[a] = std::min(lo[a], x[a]), hi[a] = std::max(hi[a], x[a]);
        rmax = std::max(rmax, b.nodes[std::size_t(v)].dt);
      }
    const int pad = int(std::ceil(rmax * t.metric.unit_mm(g) / std::min({g.spacing[0], g.spacing[1], g.spacing[2]}))) + 2;
    for (int a = 0; a < 3; ++a) lo[a] = std::max(0, lo[a] - pad), hi[a] = std::min(g.dims[a] - 1, hi[a] + pad);
    const int bx = hi[0] - lo[0] + 1, by = hi[1] - lo[1] + 1, bz = hi[2] - lo[2] + 1;
    auto id = [&](const Index3& v) {
      return std::size_t(v[0] - lo[0]) + std::size_t(bx) * (std::size_t(v[1] - lo[1]) + std::size_t(by) * std::size_t(v[2] - lo[2]));
    };
    const std::size_t cells = std::size_t(bx) * std::size_t(by) * std::size_t(bz);
    check_memory(checked_mul(cells, sizeof(int), "the rig's piece join"), "the rig's join of a piece's groups");
    std::vector<int> owner(cells, -1);  // node at a voxel of an attached group
    for (int v : members[reps.front()]) owner[id(b.nodes[std::size_t(v)].voxel)] = v;
    for (std::size_t q = 1; q < reps.size(); ++q) {
      // Breadth-first from the group's voxels to the first voxel of an attached group's node:
      // the path runs from that node's voxel to the group's.
      std::vector<Index3> seeds;
      for (int v : members[reps[q]]) seeds.push_back(b.nodes[std::size_t(v)].voxel);
      std::vector<Index3> path = object_bfs(m, seeds, lo, hi, [&](const Index3& v) { return owner[id(v)] >= 0; });
      if (path.empty()) continue;  // cannot happen inside one piece; left as it is
      std::reverse(path.begin(), path.end());
      const int h = owner[id(path.front())];
      int gnode = -1;
      for (int v : members[reps[q]])
        if (b.nodes[std::size_t(v)].voxel == path.back()) gnode = v;
      if (h < 0 || gnode < 0) continue;
      // Re-root the group at gnode: reverse the parent links up to its top (below the cut).
      int prev = -1, u = gnode;
      while (true) {
        const int par = b.nodes[std::size_t(u)].parent;
        const bool top = b.cut[std::size_t(u)] || par < 0;
        b.nodes[std::size_t(u)].parent = prev;
        b.cut[std::size_t(u)] = 0;
        if (top) break;
        prev = u;
        u = par;
      }
      // Hang it from h by the bridge chain.
      const TreeNode& hn = b.nodes[std::size_t(h)];
      const TreeNode& gn = b.nodes[std::size_t(gnode)];
      const std::vector<Ball> chain = greedy_chain(test, g, obj, path, Ball{to_vec(hn.voxel), hn.dt}, Ball{to_vec(gn.voxel), gn.dt});
      b.nodes[std::size_t(gnode)].parent = b.append_chain(h, chain);
      added += chain.size();
      for (int v : members[reps[q]]) owner[id(b.nodes[std::size_t(v)].voxel)] = v;
    }
  }
  return added;
}

// ---- 2. Significance pruning ----------------------------------------------------------------

struct Shape {
  const SkeletonTree& t;
  std::vector<std::vector<int>> adj;
  std::vector<Vec3> w;      // world mm
  std::vector<double> r;    // mm
  std::vector<char> pruned, root;
  std::vector<int> deg;     // unpruned neighbours
  double floor_mm = 1.0;    // the least radius a significance is measured against: 2 voxels
  const RestObject* obj = nullptr;  // the rest object, for the deepest ball about a fork
  mutable std::vector<char> deep_done;  // memo of deepest(): per node, found yet
  mutable std::vector<Vec3> deep_w;     // the deepest ball's centre (world mm) and radius (mm)
  mutable std::vector<double> deep_r;
  double cell_mm = 1.0, rmax = 0;                        // the bucket grid of nodes, for covered()
  std::unordered_map<long long, std::vector<int>> cells;  // (with the object only)
  mutable std::vector<char> in_chain;          // scratch of significance(): the chain's nodes

  // Cut edges (between pieces of the object) are no part of any limb: each piece's part of the
  // tree is pruned as a tree of its own, rooted at the node below the cut.
  Shape(const SkeletonTree& tree, const std::vector<char>& cut, const RestObject* object = nullptr)
      : t(tree), adj(tree.nodes.size()), obj(object) {
    const std::size_t n = tree.nodes.size();
    for (std::size_t i = 0; i < n; ++i) {
      const int p = tree.nodes[i].parent;
      if (p < 0 || cut[i]) continue;
      adj[i].push_back(p);
      adj[std::size_t(p)].push_back(int(i));
    }
    const double u = tree.metric.unit_mm(tree.grid);
    w.resize(n), r.resize(n), pruned.assign(n, 0), root.assign(n, 0), deg.resize(n);
    floor_mm = 2 * std::max({tree.grid.spacing[0], tree.grid.spacing[1], tree.grid.spacing[2]});
    for (std::size_t i = 0; i < n; ++i) {
      w[i] = tree.grid.index_to_world(tree.nodes[i].position);
      r[i] = tree.nodes[i].dt * u;
      root[i] = tree.nodes[i].parent < 0 || cut[i];
      deg[i] = int(adj[i].size());
    }
    deep_done.assign(n, 0), deep_w.resize(n), deep_r.resize(n);
    in_chain.assign(n, 0);
    if (obj && obj->mask && obj->radius && n) {
      rmax = *std::max_element(r.begin(), r.end());
      cell_mm = std::max(2 * floor_mm, rmax / 4);
      for (std::size_t i = 0; i < n; ++i) cells[cell_key(w[i])].push_back(int(i));
    }
  }
  long long cell_key(const Vec3& x) const {
    return cell_key(int(std::floor(x.x() / cell_mm)), int(std::floor(x.y() / cell_mm)), int(std::floor(x.z() / cell_mm)));
  }
  static long long cell_key(int i, int j, int k) {
    return ((static_cast<long long>(k) + 1048576) * 2097152 + (j + 1048576)) * 2097152 + (i + 1048576);
  }
  // Whether node p's ball lies inside the ball, at least twice as thick, of an unpruned node
  // outside the chain being measured, give or take `tol`: a node of a path that the spanning tree
  // runs along the inside of a noisy surface, parallel to a limb's own axis, is covered by the
  // limb's balls and adds nothing to the shape. A limb's own end reaches out of every other ball.
  bool covered(int p) const {
    if (cells.empty()) return false;
    const double tol = 2.0 * floor_mm;  // four voxels: a bump's height, and the skeleton's slop
    const Vec3& x = w[std::size_t(p)];
    const double rp = r[std::size_t(p)];
    if (2 * rp > rmax) return false;  // only a thin node can lie inside another's ball
    // A ball holding p's (give or take a bump) has its centre within its radius of p.
    const double reach = rmax + tol;
    const int i0 = int(std::floor((x.x() - reach) / cell_mm)), i1 = int(std::floor((x.x() + reach) / cell_mm));
    const int j0 = int(std::floor((x.y() - reach) / cell_mm)), j1 = int(std::floor((x.y() + reach) / cell_mm));
    const int k0 = int(std::floor((x.z() - reach) / cell_mm)), k1 = int(std::floor((x.z() + reach) / cell_mm));
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const auto it = cells.find(cell_key(i, j, k));
          if (it == cells.end()) continue;
          for (const int m : it->second) {
            if (pruned[std::size_t(m)] || in_chain[std::size_t(m)] || r[std::size_t(m)] < 2 * rp) continue;
            if ((w[std::size_t(m)] - x).norm() + rp <= r[std::size_t(m)] + tol) return true;
          }
        }
    return false;
  }
  // The deepest ball about node b: from b's voxel up the rest DT (to the voxel with the largest DT
  // within 3 voxels, while it grows: a bump of one or two voxels is a local maximum of its own,
  // and is stepped over) to a maximum, kept when its ball holds b. A branch that
  // leaves a thin node at the surface of a thick part (a twig off a path along the inside of a
  // thigh) is measured against the thick part. Without the object, b's own ball.
  void deepest(int b, Vec3& c, double& rc) const {
    if (!deep_done[std::size_t(b)]) {
      deep_done[std::size_t(b)] = 1;
      deep_w[std::size_t(b)] = w[std::size_t(b)], deep_r[std::size_t(b)] = r[std::size_t(b)];
      if (obj && obj->mask && obj->radius) {
        const Mask& m = *obj->mask;
        const double u = t.metric.unit_mm(t.grid);
        Index3 v = t.nodes[std::size_t(b)].voxel;
        double dv = obj->radius(v);
        for (int step = 0; step < 4096; ++step) {
          Index3 best = v;
          double bd = dv;
          for (int dz = -3; dz <= 3; ++dz)
            for (int dy = -3; dy <= 3; ++dy)
              for (int dx = -3; dx <= 3; ++dx) {
                const Index3 q{v[0] + dx, v[1] + dy, v[2] + dz};
                if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= m.nx() || q[1] >= m.ny() || q[2] >= m.nz()) continue;
                if (!m(q[0], q[1], q[2])) continue;
                const double dq = obj->radius(q);
                if (dq > bd) bd = dq, best = q;
              }
          if (best == v) break;
          v = best, dv = bd;
        }
        const Vec3 cw = t.grid.index_to_world(Vec3(v[0], v[1], v[2]));
        const double rc_mm = dv * u;
        if (rc_mm > r[std::size_t(b)] && (cw - w[std::size_t(b)]).norm() < rc_mm)
          deep_w[std::size_t(b)] = cw, deep_r[std::size_t(b)] = rc_mm;
      }
    }
    c = deep_w[std::size_t(b)], rc = deep_r[std::size_t(b)];
  }
  // The leaf chain from end node e: its nodes (e first) and the node it leaves from. False when
  // the chain runs into another end (a component that is one chain).
  bool chain(int e, std::vector<int>& nodes, int& base) const {
    nodes.clear();
    int prev = -1, u = e;
    while (true) {
      nodes.push_back(u);
      int next = -1;
      for (int v : adj[std::size_t(u)])
        if (!pruned[std::size_t(v)] && v != prev) next = v;
      if (next < 0) return false;
      prev = u, u = next;
      if (deg[std::size_t(u)] != 2 || root[std::size_t(u)]) {
        base = u;
        return deg[std::size_t(u)] >= 2;
      }
    }
  }
  double significance(const std::vector<int>& nodes, int base) const {
    Vec3 c;
    double rc = 0;
    deepest(base, c, rc);
    double reach = 0;
    for (int p : nodes) in_chain[std::size_t(p)] = 1;
    for (int p : nodes)
      if (!covered(p)) reach = std::max(reach, (w[std::size_t(p)] - c).norm() + r[std::size_t(p)]);
    for (int p : nodes) in_chain[std::size_t(p)] = 0;
    // A bump of one or two voxels on a noisy surface reaches at most that far beyond the ball it
    // leaves from (and a voxel of the skeleton's own slop): it is never a limb, however thin the
    // part it sits on.
    const double beyond = reach - rc;  // <= 0 where every node of the chain is covered
    if (beyond < 1.5 * floor_mm) return 0;
    return beyond / std::max(rc, floor_mm);
  }
  bool is_key(int i) const {
    return !pruned[std::size_t(i)] && (root[std::size_t(i)] || deg[std::size_t(i)] != 2);
  }
};

struct Pruning {
  std::size_t pruned_branches = 0;
};

// Prunes leaf branches below `threshold`, then, with a budget, until ends and forks fit it.
Pruning prune(Shape& s, double threshold, int budget, Progress& progress) {
  using Item = std::pair<double, int>;  // significance, end node
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  const int n = int(s.t.nodes.size());
  std::vector<int> nodes;
  int base = -1;
  auto push = [&](int e) {
    if (s.chain(e, nodes, base)) heap.push({s.significance(nodes, base), e});
  };
  long long keys = 0, roots = 0;
  for (int i = 0; i < n; ++i) {
    keys += s.is_key(i);
    roots += s.t.nodes[std::size_t(i)].parent < 0;
    if (s.deg[std::size_t(i)] == 1 && !s.root[std::size_t(i)]) push(i);
  }
  Pruning out;
  std::size_t steps = 0;
  while (!heap.empty()) {
    if ((++steps & 1023) == 0) progress.check();
    const auto [sig, e] = heap.top();
    if (sig >= threshold && keys - roots <= budget) break;
    heap.pop();
    if (s.pruned[std::size_t(e)] || s.deg[std::size_t(e)] != 1) continue;
    if (!s.chain(e, nodes, base)) continue;
    const double now = s.significance(nodes, base);
    if (now != sig) {  // the chain grew by a merge: measured again
      heap.push({now, e});
      continue;
    }
    for (int v : nodes) s.pruned[std::size_t(v)] = 1;
    --keys;  // the end
    --s.deg[std::size_t(base)];
    ++out.pruned_branches;
    if (s.deg[std::size_t(base)] == 2 && !s.root[std::size_t(base)]) {
      --keys;  // no longer a fork: the chains through it merged
      for (int v : s.adj[std::size_t(base)]) {
        if (s.pruned[std::size_t(v)]) continue;
        int prev = base, u = v;
        while (s.deg[std::size_t(u)] == 2 && !s.root[std::size_t(u)]) {
          int next = -1;
          for (int x : s.adj[std::size_t(u)])
            if (!s.pruned[std::size_t(x)] && x != prev) next = x;
          prev = u, u = next;
        }
        if (s.deg[std::size_t(u)] == 1 && !s.root[std::size_t(u)]) push(u);
      }
    }
  }
  return out;
}

// ---- 3. Joints ------------------------------------------------------------------------------

struct Candidate {
  int node;
  double score;  // degrees turned (bends), or 90 log2(ratio) (narrowings)
};


double angle_deg(const Vec3& a, const Vec3& b) {
  const double na = a.norm(), nb = b.norm();
  if (na < 1e-12 || nb < 1e-12) return 0;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0)) * kDeg;
}

// Bends and narrowings on one chain (key node first, key node last), filtered by spacing.
std::vector<Candidate> chain_bends(const Shape& s, const std::vector<int>& chain, const RigOptions& opt) {
  const std::size_t m = chain.size();
  if (m < 3) return {};
  std::vector<Vec3> pts(m);
  std::vector<double> arc(m, 0.0), rad(m);
  for (std::size_t i = 0; i < m; ++i) {
    pts[i] = s.w[std::size_t(chain[i])];
    rad[i] = s.r[std::size_t(chain[i])];
    if (i) arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).norm();
  }
  const double rmax = *std::max_element(rad.begin(), rad.end());
  // The skeleton is digital: a voxel of wiggle is no bend. Tolerances and arms have a floor of
  // a few voxels (the largest spacing).
  const double vox = std::max({s.t.grid.spacing[0], s.t.grid.spacing[1], s.t.grid.spacing[2]});
  std::vector<Candidate> cand;
  const std::vector<char> keep = douglas_peucker(pts, std::max(opt.bend * rmax, 1.5 * vox));
  // The turn at a kept vertex, between the chain's directions over arms of 2 radii (at least 3
  // voxels) before and after it, or to the chain's ends.
  auto point_at = [&](double a) {
    a = std::clamp(a, 0.0, arc.back());
    std::size_t k = std::size_t(std::upper_bound(arc.begin(), arc.end(), a) - arc.begin());
    if (k == 0) return pts.front();
    if (k >= m) return pts.back();
    const double f = (a - arc[k - 1]) / std::max(arc[k] - arc[k - 1], 1e-12);
    return Vec3(pts[k - 1] + f * (pts[k] - pts[k - 1]));
  };
  for (std::size_t i = 1; i + 1 < m; ++i) {
    if (!keep[i]) continue;
    const double L = std::max(2 * rad[i], 3 * vox);
    const double turn = angle_deg(pts[i] - point_at(arc[i] - L), point_at(arc[i] + L) - pts[i]);
    if (turn >= opt.bend_angle) cand.push_back({chain[i], turn});
  }
  // Narrowings: mean radius 1.5 radii behind against ahead.
  std::size_t lo = 0, hi = 0;
  double best = 0;
  std::size_t best_i = 0;
  for (std::size_t i = 1; i + 1 < m; ++i) {
    const double L = 1.5 * rad[i];
    double sb = 0, sa = 0;
    int nb = 0, na = 0;
    for (lo = i; lo > 0 && arc[i] - arc[lo - 1] <= L;) --lo;
    for (hi = i; hi + 1 < m && arc[hi + 1] - arc[i] <= L;) ++hi;
    for (std::size_t q = lo; q < i; ++q) sb += rad[q], ++nb;
    for (std::size_t q = i + 1; q <= hi; ++q) sa += rad[q], ++na;
    if (!nb || !na || lo == 0 || hi == m - 1) continue;  // a full window on both sides only
    const double ratio = std::max(sb / nb, sa / na) / std::max(std::min(sb / nb, sa / na), 1e-9);
    if (ratio >= opt.narrowing && ratio > best) best = ratio, best_i = i;
  }
  if (best > 0) cand.push_back({chain[best_i], 90 * std::log2(best)});
  // Spacing: strongest first; each keeps 1.5 of its radii of arc from the accepted ones and the
  // chain's ends.
  std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) {
    return a.score > b.score || (a.score == b.score && a.node < b.node);
  });
  std::map<int, std::size_t> at;
  for (std::size_t i = 0; i < m; ++i) at[chain[i]] = i;
  std::vector<Vec3> taken{pts.front(), pts.back()};
  std::vector<Candidate> out;
  for (const Candidate& c : cand) {
    const std::size_t i = at[c.node];
    const double gap = std::max(2 * rad[i], 4 * vox);
    bool ok = true;
    for (const Vec3& a : taken) ok = ok && (pts[i] - a).norm() >= gap;
    if (!ok) continue;
    taken.push_back(pts[i]);
    out.push_back(c);
  }
  return out;
}

// ---- 5. Names -------------------------------------------------------------------------------

std::string direction_name(const Vec3& v) {
  static const char* pos[3] = {"left", "back", "up"}, *neg[3] = {"right", "front", "down"};
  const double len = v.norm();
  if (len < 1e-9) return "limb";
  std::array<int, 3> ax{0, 1, 2};
  std::sort(ax.begin(), ax.end(), [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]) || (std::abs(v[a]) == std::abs(v[b]) && a < b); });
  std::string name = v[ax[0]] >= 0 ? pos[ax[0]] : neg[ax[0]];
  if (std::abs(v[ax[1]]) >= 0.4 * len) name += std::string("_") + (v[ax[1]] >= 0 ? pos[ax[1]] : neg[ax[1]]);
  return name;
}

}  // namespace

namespace {

// Pieces far smaller than the largest (ball volume under 5 %) get no joints: specks ride with the
// bone they hang from. Pieces hanging across a cut, largest first: beyond the bone budget none
// keeps a joint either.
void prune_small_pieces(Shape& s, const SkeletonTree& t, int bones) {
  const std::size_t nn = t.nodes.size();
  std::vector<int> piece(nn, -1);
  std::vector<double> vol(nn, 0.0);
  for (std::size_t i = 0; i < nn; ++i) {
    piece[i] = s.root[i] ? int(i) : piece[std::size_t(t.nodes[i].parent)];
    vol[std::size_t(piece[i])] += s.r[i] * s.r[i] * s.r[i];
  }
  const double largest = *std::max_element(vol.begin(), vol.end());
  std::vector<int> hanging;
  for (std::size_t i = 0; i < nn; ++i)
    if (s.root[i] && t.nodes[i].parent >= 0 && vol[i] >= 0.05 * largest) hanging.push_back(int(i));
  std::sort(hanging.begin(), hanging.end(), [&](int a, int c) {
    return vol[std::size_t(a)] > vol[std::size_t(c)] || (vol[std::size_t(a)] == vol[std::size_t(c)] && a < c);
  });
  std::vector<char> keep_piece(nn, 0);
  for (std::size_t q = 0; q < hanging.size() && q < std::size_t(bones); ++q) keep_piece[std::size_t(hanging[q])] = 1;
  for (std::size_t i = 0; i < nn; ++i)
    if (t.nodes[std::size_t(piece[i])].parent >= 0 && !keep_piece[std::size_t(piece[i])]) {
      s.pruned[i] = 1;
      s.deg[i] = 0;
    }
}

// Bend candidates on every chain between key nodes (walking down the tree from each key node).
std::vector<Candidate> rig_bend_candidates(const Shape& s, const SkeletonTree& t, const std::vector<char>& key,
                                           const RigOptions& opt) {
  const int n = int(t.nodes.size());
  const auto children = t.children();
  std::vector<Candidate> bends;
  for (int k = 0; k < n; ++k) {
    if (!key[std::size_t(k)]) continue;
    for (int c : children[std::size_t(k)]) {
      if (s.pruned[std::size_t(c)] || s.root[std::size_t(c)]) continue;  // pruned, or across a cut
      std::vector<int> chain{k};
      int u = c;
      while (true) {
        chain.push_back(u);
        if (key[std::size_t(u)]) break;
        int next = -1;
        for (int v : children[std::size_t(u)])
          if (!s.pruned[std::size_t(v)] && !s.root[std::size_t(v)]) next = v;
        if (next < 0) break;
        u = next;
      }
      for (const Candidate& cd : chain_bends(s, chain, opt)) bends.push_back(cd);
    }
  }
  return bends;
}

// The budget: bends by turn until the bones are spent; the chosen bends become key nodes.
// Returns each node's bend score (-1 for none).
std::vector<double> spend_bone_budget(std::vector<Candidate> bends, std::vector<char>& key, const SkeletonTree& t,
                                      int bones) {
  const int n = int(t.nodes.size());
  long long structural = 0;
  for (int i = 0; i < n; ++i) structural += key[std::size_t(i)] && t.nodes[std::size_t(i)].parent >= 0;
  std::sort(bends.begin(), bends.end(), [](const Candidate& a, const Candidate& c) {
    return a.score > c.score || (a.score == c.score && a.node < c.node);
  });
  bends.resize(std::size_t(std::clamp<long long>(bones - structural, 0, (long long)bends.size())));
  std::vector<double> bend_score(std::size_t(n), -1);
  for (const Candidate& c : bends) key[std::size_t(c.node)] = 1, bend_score[std::size_t(c.node)] = c.score;
  return bend_score;
}

// Joints in node order (parents are the first joint up the tree), their kinds, and the
// significance of ends (their branch's) and forks (their strongest end's).
TreeRig rig_joints(const Shape& s, const SkeletonTree& t, const std::vector<char>& key,
                   const std::vector<double>& bend_score, const RigOptions& opt) {
  const int n = int(t.nodes.size());
  TreeRig rig;
  rig.significance = opt.significance;
  rig.bones = opt.bones;
  rig.bend = opt.bend;
  rig.blend = opt.blend;
  std::vector<int> joint_of(std::size_t(n), -1);
  for (int i = 0; i < n; ++i) {
    if (!key[std::size_t(i)]) continue;
    RigJoint j;
    j.node = i;
    int u = t.nodes[std::size_t(i)].parent;
    while (u >= 0 && !key[std::size_t(u)]) u = t.nodes[std::size_t(u)].parent;
    j.parent = u < 0 ? -1 : joint_of[std::size_t(u)];
    if (j.parent < 0) j.kind = "root";
    else if (bend_score[std::size_t(i)] >= 0) j.kind = "bend", j.significance = bend_score[std::size_t(i)];
    else if (s.root[std::size_t(i)]) j.kind = s.deg[std::size_t(i)] >= 1 ? "branch" : "end";  // a piece across a gap
    else j.kind = s.deg[std::size_t(i)] >= 3 ? "branch" : "end";
    joint_of[std::size_t(i)] = int(rig.joints.size());
    rig.joints.push_back(j);
  }
  // Significance of ends (their branch's) and forks (their strongest end's).
  std::vector<int> nodes;
  int base = -1;
  for (RigJoint& j : rig.joints)
    if (j.kind == "end" && s.chain(j.node, nodes, base)) j.significance = s.significance(nodes, base);
  for (std::size_t q = rig.joints.size(); q-- > 1;) {
    RigJoint& j = rig.joints[q];
    if (j.parent < 0) continue;
    RigJoint& p = rig.joints[std::size_t(j.parent)];
    if (p.kind == "branch" && j.kind != "bend") p.significance = std::max(p.significance, j.significance);
  }
  return rig;
}

// Names: chains of bones from a root or fork to the next fork or end, after the direction
// they run in.
void name_rig_joints(TreeRig& rig, const Shape& s) {
  const std::size_t J = rig.joints.size();
  std::vector<std::vector<int>> jch(J);
  for (std::size_t q = 1; q < J; ++q)
    if (rig.joints[q].parent >= 0) jch[std::size_t(rig.joints[q].parent)].push_back(int(q));
  std::map<std::string, int> used;
  int roots_named = 0;
  for (std::size_t q = 0; q < J; ++q) {
    if (rig.joints[q].parent < 0) rig.joints[q].name = roots_named++ == 0 ? "root" : "root_" + std::to_string(roots_named);
  }
  // A chain runs through bends with one joint below; any other joint starts chains.
  auto continues = [&](int q) { return rig.joints[std::size_t(q)].kind == "bend" && jch[std::size_t(q)].size() == 1; };
  for (std::size_t q = 0; q < J; ++q) {
    const RigJoint& start = rig.joints[q];
    if (continues(int(q))) continue;
    for (int first : jch[q]) {
      std::vector<int> seq{first};
      while (continues(seq.back())) seq.push_back(jch[std::size_t(seq.back())].front());
      const Vec3 v = s.w[std::size_t(rig.joints[std::size_t(seq.back())].node)] - s.w[std::size_t(start.node)];
      std::string name = direction_name(v);
      const int k = ++used[name];
      // Appended piece by piece: GCC 12 takes "_" + std::to_string(k) here for an overlapping copy
      // (a false -Wrestrict).
      if (k > 1) name.append(1, '_').append(std::to_string(k));
      for (std::size_t m = 0; m < seq.size(); ++m) {
        RigJoint& j = rig.joints[std::size_t(seq[m])];
        j.name = name;
        if (m + 1 == seq.size() && j.kind == "end") j.name.append(".tip");
        else j.name.append(1, '.').append(std::to_string(m + 1));
      }
    }
  }
}

// Limits: twist +-90 degrees, and a swing cone that keeps a bone out of its grandparent's ball.
void limit_rig_joints(TreeRig& rig, const Shape& s) {
  for (RigJoint& j : rig.joints) {
    if (j.parent < 0) continue;
    const RigJoint& h = rig.joints[std::size_t(j.parent)];
    j.limits.twist_min = -90, j.limits.twist_max = 90;
    if (h.parent < 0) continue;  // hangs from a root: free swing
    const RigJoint& p = rig.joints[std::size_t(h.parent)];
    const Vec3 back = s.w[std::size_t(p.node)] - s.w[std::size_t(h.node)];
    const Vec3 dir = s.w[std::size_t(j.node)] - s.w[std::size_t(h.node)];
    const double rest = angle_deg(back, dir);
    const double subtends = back.norm() > 1e-9 ? std::asin(std::min(1.0, s.r[std::size_t(p.node)] / back.norm())) * kDeg : 90;
    j.limits.cone = std::clamp(rest - subtends, 5.0, 180.0);
  }
}

// The last steps of either rig: limits, the cut edges, the tree's rig and the counts.
void finish_rig(SkeletonTree& t, TreeRig rig, const Shape& s, const std::vector<char>& cut, Progress& progress,
                RigStats* stats) {
  limit_rig_joints(rig, s);
  for (std::size_t i = 0; i < t.nodes.size(); ++i)
    if (cut[i]) rig.cuts.push_back(int(i));
  t.rig = std::move(rig);
  progress.update("rig", 1.0);
  if (stats) {
    stats->joints = t.rig->joints.size();
    stats->bones = t.rig->joints.size() - t.roots.size();
    stats->cuts = t.rig->cuts.size();
  }
}

}  // namespace

SkeletonTree build_rig(const SkeletonTree& input, const RigOptions& opt, const RestObject* object, Progress& progress,
                       RigStats* stats) {
  opt.validate();
  if (input.nodes.empty()) throw InvalidData("the tree has no nodes");
  for (std::size_t i = 0; i < input.nodes.size(); ++i) {
    const TreeNode& n = input.nodes[i];
    if ((n.position - to_vec(n.voxel)).norm() > 1e-6)
      throw InvalidData("node " + std::to_string(i) + " is posed: rig a rest tree (voxrig skeleton's output)");
  }
  if (object && object->mask && object->mask->dims() != input.grid.dims)
    throw InvalidData("the object's grid differs from the tree's");
  SkeletonTree t = input;
  t.rig.reset();
  progress.update("rig", 0.0);
  // 1. Bridges.
  Bridged b = add_bridges(t, object, progress);
  if (object && object->mask) join_groups(t, b, *object, progress);
  std::size_t bridges = 0;
  for (std::size_t i = input.nodes.size(); i < b.nodes.size(); ++i) bridges += b.nodes[i].bridge;
  renumber(t, b);
  progress.update("rig", 0.4);
  std::string template_note;
  if (opt.templ != RigTemplate::none) {
    rig_detail::TemplateOutcome fit = rig_detail::fit_template(t, b, object, opt, progress);
    if (fit.fitted) {
      finish_rig(t, std::move(fit.rig), Shape(t, b.cut), b.cut, progress, stats);
      if (stats) {
        std::size_t added = 0;
        for (const TreeNode& nd : t.nodes) added += nd.bridge;
        stats->bridges = added;
        stats->templ = fit.templ;
        stats->fit_cost = fit.cost;
        stats->up = fit.up, stats->front = fit.front, stats->left = fit.left, stats->frame_source = fit.frame_source;
      }
      return t;
    }
    if (opt.templ != RigTemplate::automatic)
      throw InvalidData("--template " + std::string(to_string(opt.templ)) + ": " + fit.why);
    template_note = "no template fits: " + fit.why;
  }
  // 2. Pruning.
  Shape s(t, b.cut, object);
  prune_small_pieces(s, t, opt.bones);
  const Pruning pr = prune(s, opt.significance, opt.bones, progress);
  const int n = int(t.nodes.size());
  std::vector<char> key(std::size_t(n), 0);
  for (int i = 0; i < n; ++i) key[std::size_t(i)] = s.is_key(i);
  // 3. Bends on every chain between key nodes.
  std::vector<Candidate> bends = rig_bend_candidates(s, t, key, opt);
  // 4. The budget.
  const std::vector<double> bend_score = spend_bone_budget(std::move(bends), key, t, opt.bones);
  TreeRig rig = rig_joints(s, t, key, bend_score, opt);
  // 5. Names.
  name_rig_joints(rig, s);
  // 6. Limits, cuts.
  finish_rig(t, std::move(rig), s, b.cut, progress, stats);
  if (stats) {
    stats->bridges = bridges;
    stats->pruned_branches = pr.pruned_branches;
    stats->template_note = template_note;
  }
  return t;
}

}  // namespace voxrig
