// Template rigs: the humanoid and quadruped templates fitted to a rest tree (rig/template.hpp).
#include "voxrig/rig/template.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <numeric>
#include <queue>
#include <unordered_map>
#include <stdexcept>
#include <string>
#include <vector>

#include "rig_internal.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/rig/rig.hpp"

namespace voxrig {

RigTemplate parse_rig_template(const std::string& name) {
  if (name == "auto") return RigTemplate::automatic;
  if (name == "humanoid") return RigTemplate::humanoid;
  if (name == "quadruped") return RigTemplate::quadruped;
  if (name == "none") return RigTemplate::none;
  throw InvalidArgument("--template must be humanoid, quadruped, auto or none, not '" + name + "'");
}

std::string_view to_string(RigTemplate t) {
  switch (t) {
    case RigTemplate::automatic: return "auto";
    case RigTemplate::humanoid: return "humanoid";
    case RigTemplate::quadruped: return "quadruped";
    case RigTemplate::none: return "none";
  }
  return "?";
}

const std::vector<std::string>& template_joint_names(RigTemplate t) {
  static const std::vector<std::string> human = [] {
    std::vector<std::string> v{"pelvis", "spine", "spine.1", "chest", "neck", "head", "head.tip"};
    for (const char* side : {".L", ".R"})
      for (const char* j : {"clavicle", "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "toe"})
        v.push_back(std::string(j) + side);
    for (const char* j : {"hand.L.tip", "hand.R.tip", "toe.L.tip", "toe.R.tip"}) v.push_back(j);
    return v;
  }();
  static const std::vector<std::string> quad = [] {
    std::vector<std::string> v{"pelvis", "spine", "chest", "neck", "head", "head.tip"};
    for (const char* side : {".L", ".R"})
      for (const char* j : {"shoulder", "elbow", "wrist", "front_toe", "hip", "knee", "ankle", "toe"})
        v.push_back(std::string(j) + side);
    for (const char* j : {"front_toe.L.tip", "front_toe.R.tip", "toe.L.tip", "toe.R.tip"}) v.push_back(j);
    return v;
  }();
  static const std::vector<std::string> none;
  return t == RigTemplate::humanoid ? human : t == RigTemplate::quadruped ? quad : none;
}

namespace rig_detail {
namespace {

constexpr double kPi = 3.14159265358979323846;

Vec3 unit(const Vec3& v) {
  const double n = v.norm();
  return n > 1e-12 ? Vec3(v / n) : Vec3::Zero();
}

// The main piece of the tree (uncut edges) as an undirected graph in world mm, rooted for
// lowest-common-ancestor queries at its thickest node.
struct Graph {
  const SkeletonTree& t;
  int n = 0;
  std::vector<std::vector<int>> adj;
  std::vector<Vec3> w;
  std::vector<double> r;  // mm
  std::vector<char> in;   // in the main piece
  int top = -1;           // the thickest node: the LCA root
  std::vector<int> par, depth;
  std::vector<double> arc;  // along the tree from `top`, mm
  double vox = 1;           // the largest spacing, mm
  double extent = 0;        // the main piece's largest extent (balls included), mm

  Graph(const SkeletonTree& tree, const std::vector<char>& cut) : t(tree), n(int(tree.nodes.size())), adj(tree.nodes.size()) {
    const double u = t.metric.unit_mm(t.grid);
    vox = std::max({t.grid.spacing[0], t.grid.spacing[1], t.grid.spacing[2]});
    w.resize(std::size_t(n)), r.resize(std::size_t(n));
    for (int i = 0; i < n; ++i) {
      w[std::size_t(i)] = t.grid.index_to_world(t.nodes[std::size_t(i)].position);
      r[std::size_t(i)] = t.nodes[std::size_t(i)].dt * u;
      const int p = t.nodes[std::size_t(i)].parent;
      if (p >= 0 && !cut[std::size_t(i)]) adj[std::size_t(i)].push_back(p), adj[std::size_t(p)].push_back(i);
    }
    // Pieces by ball volume; the largest is the body.
    std::vector<int> comp(std::size_t(n), -1);
    std::vector<double> vol;
    for (int s = 0; s < n; ++s) {
      if (comp[std::size_t(s)] >= 0) continue;
      const int c = int(vol.size());
      vol.push_back(0);
      std::vector<int> st{s};
      comp[std::size_t(s)] = c;
      while (!st.empty()) {
        const int x = st.back();
        st.pop_back();
        vol.back() += std::pow(r[std::size_t(x)], 3);
        for (int y : adj[std::size_t(x)])
          if (comp[std::size_t(y)] < 0) comp[std::size_t(y)] = c, st.push_back(y);
      }
    }
    const int main = int(std::max_element(vol.begin(), vol.end()) - vol.begin());
    in.assign(std::size_t(n), 0);
    Vec3 lo = Vec3::Constant(1e300), hi = Vec3::Constant(-1e300);
    for (int i = 0; i < n; ++i)
      if (comp[std::size_t(i)] == main) {
        in[std::size_t(i)] = 1;
        if (top < 0 || r[std::size_t(i)] > r[std::size_t(top)]) top = i;
        lo = lo.cwiseMin(w[std::size_t(i)] - Vec3::Constant(r[std::size_t(i)]));
        hi = hi.cwiseMax(w[std::size_t(i)] + Vec3::Constant(r[std::size_t(i)]));
      }
    extent = (hi - lo).maxCoeff();
    par.assign(std::size_t(n), -1), depth.assign(std::size_t(n), 0), arc.assign(std::size_t(n), 0);
    std::deque<int> q{top};
    std::vector<char> seen(std::size_t(n), 0);
    seen[std::size_t(top)] = 1;
    while (!q.empty()) {
      const int x = q.front();
      q.pop_front();
      for (int y : adj[std::size_t(x)])
        if (!seen[std::size_t(y)]) {
          seen[std::size_t(y)] = 1;
          par[std::size_t(y)] = x;
          depth[std::size_t(y)] = depth[std::size_t(x)] + 1;
          arc[std::size_t(y)] = arc[std::size_t(x)] + (w[std::size_t(y)] - w[std::size_t(x)]).norm();
          q.push_back(y);
        }
    }
  }
  int lca(int a, int b) const {
    while (depth[std::size_t(a)] > depth[std::size_t(b)]) a = par[std::size_t(a)];
    while (depth[std::size_t(b)] > depth[std::size_t(a)]) b = par[std::size_t(b)];
    while (a != b) a = par[std::size_t(a)], b = par[std::size_t(b)];
    return a;
  }
  double dist(int a, int b) const { return arc[std::size_t(a)] + arc[std::size_t(b)] - 2 * arc[std::size_t(lca(a, b))]; }
  // The node where the paths between a, b and c meet.
  int median(int a, int b, int c) const {
    const int x = lca(a, b), y = lca(a, c), z = lca(b, c);
    int m = x;
    if (depth[std::size_t(y)] > depth[std::size_t(m)]) m = y;
    if (depth[std::size_t(z)] > depth[std::size_t(m)]) m = z;
    return m;
  }
  std::vector<int> path(int a, int b) const {
    const int c = lca(a, b);
    std::vector<int> up, down;
    for (int x = a; x != c; x = par[std::size_t(x)]) up.push_back(x);
    for (int x = b; x != c; x = par[std::size_t(x)]) down.push_back(x);
    up.push_back(c);
    up.insert(up.end(), down.rbegin(), down.rend());
    return up;
  }
};

// ---- Prominent ends ---------------------------------------------------------------------------
// Leaf branches pruned by their reach beyond the ball they leave from (mm, absolute: a bump of
// the surface reaches a voxel or two, a finger a few centimetres, a leg most of the body), least
// first, until K ends are left: the K most prominent extremities, whatever the surface's noise.
struct Ends {
  std::vector<int> ends;
  std::vector<double> reach;  // each end's branch reach at K ends
  double next = 0;            // the strongest end left out that is a limb of its own
};

Ends prominent_ends(const Graph& g, int K, Progress& progress) {
  const int n = g.n;
  std::vector<int> deg(std::size_t(n), 0);
  std::vector<char> pruned(std::size_t(n), 0);
  int count = 0;
  for (int i = 0; i < n; ++i)
    if (g.in[std::size_t(i)]) {
      deg[std::size_t(i)] = int(g.adj[std::size_t(i)].size());
      count += deg[std::size_t(i)] == 1;
    }
  std::vector<int> nodes;
  auto chain = [&](int e, int& base) {
    nodes.clear();
    int prev = -1, u = e;
    while (true) {
      nodes.push_back(u);
      int next = -1;
      for (int v : g.adj[std::size_t(u)])
        if (!pruned[std::size_t(v)] && v != prev) next = v;
      if (next < 0) return false;
      prev = u, u = next;
      if (deg[std::size_t(u)] != 2) {
        base = u;
        return deg[std::size_t(u)] >= 3;
      }
    }
  };
  auto reach = [&](int base) {
    double m = 0;
    for (int p : nodes) m = std::max(m, (g.w[std::size_t(p)] - g.w[std::size_t(base)]).norm() + g.r[std::size_t(p)]);
    return std::max(0.0, m - g.r[std::size_t(base)]);
  };
  // Covered tips: a branch whose tip lies inside the ball of a node off the branch (one of two
  // paths through one limb's medial sheet, at a low thinness) adds nothing to the shape there,
  // however far it reaches from its fork: it counts for nothing. A twig that reaches under
  // three voxels is measured by its reach alone (it goes first either way).
  double rmax = 0;
  for (int i = 0; i < n; ++i)
    if (g.in[std::size_t(i)]) rmax = std::max(rmax, g.r[std::size_t(i)]);
  const double cell = std::max({8 * g.vox, 0.5 * rmax, 1e-9});
  std::unordered_map<long long, std::vector<int>> grid;
  auto key = [&](long long x, long long y, long long z) { return (x * 73856093LL) ^ (y * 19349663LL) ^ (z * 83492791LL); };
  auto cell_of = [&](const Vec3& p) {
    return std::array<long long, 3>{(long long)std::floor(p.x() / cell), (long long)std::floor(p.y() / cell),
                                    (long long)std::floor(p.z() / cell)};
  };
  for (int i = 0; i < n; ++i)
    if (g.in[std::size_t(i)]) {
      const auto c = cell_of(g.w[std::size_t(i)]);
      grid[key(c[0], c[1], c[2])].push_back(i);
    }
  std::vector<int> stamp(std::size_t(n), -1);
  int stamp_id = 0;
  const long long rings = (long long)std::ceil(rmax / cell);
  auto covered = [&](int e) {
    ++stamp_id;
    for (int v : nodes) stamp[std::size_t(v)] = stamp_id;
    const Vec3& p = g.w[std::size_t(e)];
    const auto c = cell_of(p);
    for (long long dz = -rings; dz <= rings; ++dz)
      for (long long dy = -rings; dy <= rings; ++dy)
        for (long long dx = -rings; dx <= rings; ++dx) {
          const auto it = grid.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == grid.end()) continue;
          for (int q : it->second)
            if (!pruned[std::size_t(q)] && stamp[std::size_t(q)] != stamp_id &&
                (g.w[std::size_t(q)] - p).norm() < g.r[std::size_t(q)])
              return true;
        }
    return false;
  };
  auto prominence = [&](int e, int b) {
    const double rc = reach(b);
    return rc < 3 * g.vox || !covered(e) ? rc : 0.0;
  };
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  int base = -1;
  for (int i = 0; i < n; ++i)
    if (g.in[std::size_t(i)] && deg[std::size_t(i)] == 1 && chain(i, base)) heap.push({prominence(i, base), i});
  Ends out;
  std::vector<std::pair<double, int>> cut_ends;  // each pruned end's reach and fork
  std::size_t steps = 0;
  while (count > K && !heap.empty()) {
    if ((++steps & 1023) == 0) progress.check();
    const auto [rho, e] = heap.top();
    heap.pop();
    if (pruned[std::size_t(e)] || deg[std::size_t(e)] != 1 || !chain(e, base)) continue;
    const double now = prominence(e, base);
    if (now > rho + 1e-9) {
      heap.push({now, e});
      continue;
    }
    for (int v : nodes) pruned[std::size_t(v)] = 1;
    --deg[std::size_t(base)];
    --count;
    cut_ends.push_back({now, base});
  }
  // Where each kept end's chain runs (the end back to its fork), as the fraction of the way out
  // from the fork.
  std::unordered_map<int, double> out_along;
  for (int i = 0; i < n; ++i)
    if (g.in[std::size_t(i)] && !pruned[std::size_t(i)] && deg[std::size_t(i)] == 1) {
      out.ends.push_back(i);
      const bool ok = chain(i, base);
      out.reach.push_back(ok ? prominence(i, base) : g.extent);
      if (!ok) continue;
      const double len = (g.w[std::size_t(i)] - g.w[std::size_t(base)]).norm();
      if (len > 0)
        for (int v : nodes) out_along[v] = (g.w[std::size_t(v)] - g.w[std::size_t(base)]).norm() / len;
    }
  // The strongest end left out that is a limb of its own: an end that forks from the outer half
  // of a kept end's chain is part of that limb (a thumb off the hand, a heel off the foot, once
  // the voxels are fine enough to show them), not one more limb.
  for (const auto& [rc, at] : cut_ends) {
    const auto it = out_along.find(at);
    if (it != out_along.end() && it->second >= 0.5) continue;
    out.next = std::max(out.next, rc);
  }
  return out;
}

// ---- Fitting ----------------------------------------------------------------------------------

// One assignment of ends to the template's chains, its cost and, when it breaks a rule, the
// chain that rule is about.
struct Assignment {
  int head = -1, tail = -1;
  std::array<int, 2> arms{-1, -1}, legs{-1, -1};  // humanoid: arms, legs; quadruped: front, hind
  int pelvis = -1, chest = -1;
  double cost = 1e300;
  std::string broken;  // empty when every rule holds
};

// The mean radius of a path's nodes between arc fractions f0 and f1 (w, r: world mm and radius
// mm of every node, spliced ones included).
double mean_radius(const std::vector<Vec3>& w, const std::vector<double>& r, const std::vector<int>& p, double f0,
                   double f1) {
  if (p.size() < 2) return p.empty() ? 0 : r[std::size_t(p[0])];
  std::vector<double> a(p.size(), 0);
  for (std::size_t i = 1; i < p.size(); ++i) a[i] = a[i - 1] + (w[std::size_t(p[i])] - w[std::size_t(p[i - 1])]).norm();
  double s = 0;
  int k = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (a[i] >= f0 * a.back() && a[i] <= f1 * a.back()) s += r[std::size_t(p[i])], ++k;
  return k ? s / k : r[std::size_t(p[p.size() / 2])];
}

double mean_radius(const Graph& g, const std::vector<int>& p, double f0, double f1) { return mean_radius(g.w, g.r, p, f0, f1); }

// Where an end's branch leaves the axis from a to b, as a fraction of the axis' length from a.
double attach_fraction(const Graph& g, int end, int a, int b) {
  const int m = g.median(end, a, b);
  const double len = g.dist(a, b);
  return len > 0 ? g.dist(a, m) / len : 0;
}

double sq(double x) { return x * x; }

// std::clamp, but an empty range gives its low end instead of undefined behaviour (short chains).
template <class T>
T clamp_to(T v, T lo, T hi) {
  return std::max(lo, std::min(v, hi));
}

// A chain too short to carry its template joints.
struct TooShort {};
void need(const std::vector<int>& p, std::size_t n) {
  if (p.size() < n) throw TooShort{};
}

Assignment score_humanoid(const Graph& g, int h, std::array<int, 2> arms, std::array<int, 2> legs) {
  Assignment as;
  as.head = h, as.arms = arms, as.legs = legs;
  const int P = g.median(legs[0], legs[1], h), C = g.median(arms[0], arms[1], h);
  as.pelvis = P, as.chest = C;
  const double axis = g.dist(P, h);
  if (P == C || axis <= 0) {
    as.broken = "spine";
    return as;
  }
  const Vec3 up = unit(g.w[std::size_t(C)] - g.w[std::size_t(P)]);
  double cost = 0;
  std::string broken;
  auto rule = [&](bool ok, const char* chain, double penalty) {
    if (!ok && broken.empty()) broken = chain;
    cost += penalty;
  };
  // Arms leave the upper half of the axis; legs leave at the pelvis.
  for (int a : arms) {
    const double f = attach_fraction(g, a, P, h);
    rule(f >= 0.35 && f <= 0.97, "arms", sq(std::max(0.0, 0.5 - f)) + sq(std::max(0.0, f - 0.95)));
  }
  // Legs run down, opposite the spine; arms do not run along it.
  Vec3 legdir = Vec3::Zero();
  for (int l : legs) {
    const Vec3 d = unit(g.w[std::size_t(l)] - g.w[std::size_t(P)]);
    legdir += d;
    const double c = d.dot(up);
    rule(c <= -0.5, "legs", sq(1 + c));
  }
  for (int a : arms) {
    const double c = unit(g.w[std::size_t(a)] - g.w[std::size_t(C)]).dot(up);
    rule(c <= 0.8, "arms", sq(std::max(0.0, c - 0.3)));
  }
  // The head goes on up.
  const double ch = unit(g.w[std::size_t(h)] - g.w[std::size_t(C)]).dot(up);
  rule(ch >= 0.3, "head", sq(1 - ch));
  // Pairs match: lengths alike, sides apart.
  const double la0 = g.dist(C, arms[0]), la1 = g.dist(C, arms[1]), ll0 = g.dist(P, legs[0]), ll1 = g.dist(P, legs[1]);
  const double sa = std::abs(la0 - la1) / (la0 + la1), sl = std::abs(ll0 - ll1) / (ll0 + ll1);
  rule(sa < 0.25, "arms", 4 * sq(sa));
  rule(sl < 0.25, "legs", 4 * sq(sl));
  // Legs are long and thicker than arms.
  const double ll = 0.5 * (ll0 + ll1), la = 0.5 * (la0 + la1);
  rule(ll >= 0.45 * axis && ll <= 2.5 * axis, "legs", sq(std::log(ll / axis)) * 0.5);
  rule(la >= 0.3 * ll && la <= 1.6 * ll, "arms", sq(std::log(la / ll)) * 0.5);
  double rl = 0, ra = 0;
  for (int l : legs) rl += mean_radius(g, g.path(P, l), 0.2, 0.6);
  for (int a : arms) ra += mean_radius(g, g.path(C, a), 0.3, 0.7);
  rule(ra < 1.3 * rl, "arms", sq(std::max(0.0, ra / std::max(rl, 1e-9) - 0.9)));
  as.cost = cost;
  as.broken = broken;
  return as;
}

Assignment score_quadruped(const Graph& g, int h, int tail, std::array<int, 2> front, std::array<int, 2> hind) {
  Assignment as;
  as.head = h, as.tail = tail, as.arms = front, as.legs = hind;
  const int P = g.median(hind[0], hind[1], h), C = g.median(front[0], front[1], h);
  as.pelvis = P, as.chest = C;
  const double axis = g.dist(P, h), body = g.dist(P, C);
  if (P == C || axis <= 0 || body <= 0) {
    as.broken = "spine";
    return as;
  }
  const Vec3 fwd = unit(g.w[std::size_t(C)] - g.w[std::size_t(P)]);
  double cost = 0;
  std::string broken;
  auto rule = [&](bool ok, const char* chain, double penalty) {
    if (!ok && broken.empty()) broken = chain;
    cost += penalty;
  };
  // Front legs leave the front of the body, hind legs its back.
  for (int f : front) {
    const double a = attach_fraction(g, f, P, h);
    rule(a * axis >= 0.5 * body, "front legs", sq(std::max(0.0, 0.7 - a * axis / body)));
  }
  // Four legs side by side, across the spine.
  Vec3 fd = Vec3::Zero(), hd = Vec3::Zero();
  for (int f : front) fd += unit(g.w[std::size_t(f)] - g.w[std::size_t(C)]);
  for (int b : hind) hd += unit(g.w[std::size_t(b)] - g.w[std::size_t(P)]);
  const double pf = unit(g.w[std::size_t(front[0])] - g.w[std::size_t(C)]).dot(unit(g.w[std::size_t(front[1])] - g.w[std::size_t(C)]));
  const double ph = unit(g.w[std::size_t(hind[0])] - g.w[std::size_t(P)]).dot(unit(g.w[std::size_t(hind[1])] - g.w[std::size_t(P)]));
  rule(pf >= 0.4, "front legs", sq(1 - pf));
  rule(ph >= 0.4, "hind legs", sq(1 - ph));
  const Vec3 down = unit(fd + hd);
  rule(unit(fd).dot(unit(hd)) >= 0.5, "hind legs", sq(1 - unit(fd).dot(unit(hd))));
  const double across = std::abs(down.dot(fwd));
  rule(across <= 0.6, "hind legs", sq(across));
  // The head beyond the front legs, not down among them; the tail behind the hind legs.
  const Vec3 hv = unit(g.w[std::size_t(h)] - g.w[std::size_t(C)]);
  rule(hv.dot(down) <= 0.6 && hv.dot(fwd) >= -0.2, "head", sq(std::max(0.0, hv.dot(down))) + sq(std::max(0.0, -hv.dot(fwd))));
  if (tail >= 0) {
    const Vec3 tv = unit(g.w[std::size_t(tail)] - g.w[std::size_t(P)]);
    rule(tv.dot(fwd) <= 0.2 && tv.dot(down) <= 0.8 && g.median(tail, P, h) != C, "tail",
         sq(std::max(0.0, tv.dot(fwd) + 0.5)));
  }
  // The neck and head are thicker than a tail, measured on their outer halves (short of the
  // tips): the path from the pelvis may run through the rump for a third of its length before the
  // tail leaves it (a noisy horse's, where the whole path's mean made the tail the thicker).
  if (tail >= 0) {
    const double rn = mean_radius(g, g.path(C, h), 0.5, 0.9), rt = mean_radius(g, g.path(P, tail), 0.5, 0.9);
    rule(rn > rt, "head", sq(std::max(0.0, rt / std::max(rn, 1e-9) - 0.8)) * 4);
  }
  const double lf0 = g.dist(C, front[0]), lf1 = g.dist(C, front[1]), lh0 = g.dist(P, hind[0]), lh1 = g.dist(P, hind[1]);
  const double sf = std::abs(lf0 - lf1) / (lf0 + lf1), sh = std::abs(lh0 - lh1) / (lh0 + lh1);
  rule(sf < 0.25, "front legs", 4 * sq(sf));
  rule(sh < 0.25, "hind legs", 4 * sq(sh));
  const double lf = 0.5 * (lf0 + lf1), lh = 0.5 * (lh0 + lh1);
  rule(lf >= 0.5 * lh && lf <= 2 * lh, "front legs", sq(std::log(lf / lh)));
  as.cost = cost;
  as.broken = broken;
  return as;
}

// Every assignment of the ends to one template's chains; the cheapest that keeps every rule,
// else the cheapest with the chain its first broken rule is about.
Assignment best_assignment(const Graph& g, RigTemplate templ, const std::vector<int>& ends, bool with_tail) {
  Assignment best, best_broken;
  const int k = int(ends.size());
  auto consider = [&](const Assignment& a) {
    Assignment& slot = a.broken.empty() ? best : best_broken;
    if (a.cost < slot.cost) slot = a;
  };
  std::vector<int> idx(static_cast<std::size_t>(k));
  std::iota(idx.begin(), idx.end(), 0);
  // Permutations of the ends over the slots: head, [tail], limb pair A, limb pair B; pairs
  // unordered (sides are told apart later).
  const int need = with_tail ? 6 : 5;
  if (k != need) return best;
  std::sort(idx.begin(), idx.end());
  do {
    const int h = ends[std::size_t(idx[0])];
    int o = 1;
    const int tl = with_tail ? ends[std::size_t(idx[std::size_t(o++)])] : -1;
    const std::array<int, 2> A{ends[std::size_t(idx[std::size_t(o)])], ends[std::size_t(idx[std::size_t(o + 1)])]};
    const std::array<int, 2> B{ends[std::size_t(idx[std::size_t(o + 2)])], ends[std::size_t(idx[std::size_t(o + 3)])]};
    if (A[0] > A[1] || B[0] > B[1]) continue;  // each pair once
    consider(templ == RigTemplate::humanoid ? score_humanoid(g, h, A, B) : score_quadruped(g, h, tl, A, B));
  } while (std::next_permutation(idx.begin(), idx.end()));
  return best.cost < 1e300 ? best : best_broken;
}

// ---- Placing the joints -----------------------------------------------------------------------

struct Builder {
  SkeletonTree& t;
  Bridged& b;
  const Graph& g;
  const RestObject* obj;
  std::vector<Vec3> w;     // world mm of every node, new ones included
  std::vector<double> r;   // mm

  Builder(SkeletonTree& tree, Bridged& br, const Graph& graph, const RestObject* o)
      : t(tree), b(br), g(graph), obj(o), w(graph.w), r(graph.r) {}

  int parent(int x) const { return t.nodes[std::size_t(x)].parent; }
  bool is_ancestor(int a, int x) const {
    for (; x >= 0; x = parent(x))
      if (x == a) return true;
    return false;
  }
  // Re-roots the main piece at p: the parent links from p to the piece's top are reversed; p
  // becomes the first root.
  void reroot(int p) {
    int prev = -1, u = p;
    while (true) {
      const int up = parent(u);
      const bool top = up < 0 || b.cut[std::size_t(u)];
      t.nodes[std::size_t(u)].parent = prev;
      b.cut[std::size_t(u)] = 0;
      if (top) {
        auto it = std::find(t.roots.begin(), t.roots.end(), u);
        if (it != t.roots.end()) t.roots.erase(it);
        break;
      }
      prev = u, u = up;
    }
    // The main piece's link across a cut, if it had one, is no limb: it is dropped.
    t.nodes[std::size_t(p)].parent = -1;
    t.roots.insert(t.roots.begin(), p);
    t.root = p;
  }
  // The path from joint node x down to end e, re-hanging e's branch from x when x is not on the
  // way from e to the root: the first node of the branch below their common ancestor then hangs
  // from x. Returns the nodes x, ..., e.
  std::vector<int> chain(int x, int e) {
    if (!is_ancestor(x, e)) {
      std::vector<int> up_e;
      for (int u = e; u >= 0; u = parent(u)) up_e.push_back(u);
      int y = x;
      while (std::find(up_e.begin(), up_e.end(), y) == up_e.end()) y = parent(y);
      const auto at = std::find(up_e.begin(), up_e.end(), y);
      if (at == up_e.begin()) throw TooShort{};  // e above x: no chain hangs that way
      const int f = *(at - 1);  // the child of y towards e
      t.nodes[std::size_t(f)].parent = x;
    }
    std::vector<int> p;
    for (int u = e; u != x; u = parent(u)) p.push_back(u);
    p.push_back(x);
    std::reverse(p.begin(), p.end());
    return p;
  }
  // As chain(), but the path shares no node but x with the paths to `avoid`: where it runs along
  // one of them first, its first node of its own hangs from x.
  std::vector<int> own_chain(int x, int e, const std::vector<int>& avoid) {
    std::vector<int> p = chain(x, e);
    std::size_t i = 1;
    auto shared = [&](int v) {
      for (int a : avoid)
        if (a != e && is_ancestor(v, a)) return true;
      return false;
    };
    while (i + 1 < p.size() && shared(p[i])) ++i;
    if (i > 1) {
      t.nodes[std::size_t(p[i])].parent = x;
      p.erase(p.begin() + 1, p.begin() + std::ptrdiff_t(i));
    }
    return p;
  }
  std::vector<double> arcs(const std::vector<int>& p) const {
    std::vector<double> a(p.size(), 0);
    for (std::size_t i = 1; i < p.size(); ++i) a[i] = a[i - 1] + (w[std::size_t(p[i])] - w[std::size_t(p[i - 1])]).norm();
    return a;
  }
  // Progress along a chain: the running maximum of the distance from its first node. A path
  // that wanders (the skeleton tree hopping between touching fingers) makes no progress, so
  // proportions along a limb stay proportions of its length.
  std::vector<double> reach(const std::vector<int>& p) const {
    std::vector<double> a(p.size(), 0);
    for (std::size_t i = 1; i < p.size(); ++i)
      a[i] = std::max(a[i - 1], (w[std::size_t(p[i])] - w[std::size_t(p[0])]).norm());
    return a;
  }
  static std::size_t at_arc(const std::vector<double>& a, double s) {
    std::size_t k = std::size_t(std::lower_bound(a.begin(), a.end(), s) - a.begin());
    if (k >= a.size()) return a.size() - 1;
    if (k > 0 && s - a[k - 1] < a[k] - s) --k;
    return k;
  }
  // Radii along a path, averaged over +-half a radius of arc (at least a voxel).
  std::vector<double> smooth_radii(const std::vector<int>& p, const std::vector<double>& a) const {
    std::vector<double> s(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double L = std::max(0.5 * r[std::size_t(p[i])], g.vox);
      double sum = 0;
      int k = 0;
      for (std::size_t j = i; j < p.size() && a[j] - a[i] <= L; ++j) sum += r[std::size_t(p[j])], ++k;
      for (std::size_t j = i; j-- > 0 && a[i] - a[j] <= L;) sum += r[std::size_t(p[j])], ++k;
      s[i] = sum / k;
    }
    return s;
  }
  // Degrees the path turns at i, over arms of 2 radii (at least 3 voxels).
  double turn(const std::vector<int>& p, const std::vector<double>& a, std::size_t i) const {
    const double L = std::max(2 * r[std::size_t(p[i])], 3 * g.vox);
    const Vec3 before = w[std::size_t(p[at_arc(a, a[i] - L)])], after = w[std::size_t(p[at_arc(a, a[i] + L)])];
    const Vec3 u = w[std::size_t(p[i])] - before, v = after - w[std::size_t(p[i])];
    if (u.norm() < 1e-9 || v.norm() < 1e-9) return 0;
    return std::acos(std::clamp(u.dot(v) / (u.norm() * v.norm()), -1.0, 1.0)) * 180 / kPi;
  }
  // The strongest bend between arc fractions f0 and f1 of the path, if it turns at least `min`
  // degrees; else the node at fraction `f`.
  std::size_t bend_or(const std::vector<int>& p, const std::vector<double>& a, double f0, double f1, double f,
                      double min) const {
    double best = min;
    std::size_t at = at_arc(a, f * a.back());
    for (std::size_t i = 1; i + 1 < p.size(); ++i) {
      if (a[i] < f0 * a.back() || a[i] > f1 * a.back()) continue;
      const double tu = turn(p, a, i);
      if (tu > best) best = tu, at = i;
    }
    return at;
  }
  bool inside(const Vec3& world, Index3& v) const {
    const Vec3 ijk = t.grid.world_to_index(world);
    for (int k = 0; k < 3; ++k) {
      v[k] = int(std::lround(ijk[k]));
      if (v[k] < 0 || v[k] >= t.grid.dims[k]) return false;
    }
    return !obj || !obj->mask || (*obj->mask)(v[0], v[1], v[2]);
  }
  // A new node at world point x (an object voxel), its ball the rest DT there (or, for a tree
  // alone, the largest ball about it inside the ball of the node `near`).
  int new_node(const Vec3& x, int near, int parent_node) {
    Index3 v;
    if (!inside(x, v)) return -1;
    TreeNode nn;
    nn.voxel = v;
    nn.position = Vec3(v[0], v[1], v[2]);
    const double u = t.metric.unit_mm(t.grid);
    const Vec3 xw = t.grid.index_to_world(nn.position);
    if (obj && obj->radius) nn.dt = obj->radius(v);
    else nn.dt = std::max(0.0, t.nodes[std::size_t(near)].dt - (xw - w[std::size_t(near)]).norm() / u);
    if (t.metric.kind != MetricKind::euclidean) nn.dt = std::floor(nn.dt);
    if (nn.dt <= 0) return -1;
    nn.parent = parent_node;
    nn.bridge = true;
    t.nodes.push_back(nn);
    b.cut.push_back(0);
    w.push_back(xw);
    r.push_back(nn.dt * u);
    return int(t.nodes.size()) - 1;
  }
  // Splices a new node at x between path nodes p[i] and p[i+1]; returns it, or p[i] when x is no
  // object voxel.
  int splice(std::vector<int>& p, std::size_t i, const Vec3& x) {
    const int nn = new_node(x, p[i], p[i]);
    if (nn < 0) return p[i];
    if (i + 1 < p.size()) t.nodes[std::size_t(p[i + 1])].parent = nn;
    p.insert(p.begin() + std::ptrdiff_t(i + 1), nn);
    return nn;
  }
  // A tip: the last object voxel along the path's end direction, appended after its end.
  int tip(std::vector<int>& p) {
    const std::vector<double> a = arcs(p);
    const int e = p.back();
    const double L = std::max(2 * r[std::size_t(e)], 3 * g.vox);
    const Vec3 d = unit(w[std::size_t(e)] - w[std::size_t(p[at_arc(a, a.back() - L)])]);
    if (d.norm() < 0.5) return e;
    Vec3 last = w[std::size_t(e)];
    Index3 v;
    bool any = false;
    const double limit = obj && obj->mask ? 2 * r[std::size_t(e)] + 2 * g.vox : 0.5 * r[std::size_t(e)];
    for (double s = 0.5 * g.vox; s <= limit; s += 0.5 * g.vox) {
      const Vec3 x = w[std::size_t(e)] + s * d;
      if (!inside(x, v)) break;
      last = x, any = true;
    }
    if (!any) return e;
    const int nn = new_node(last, e, e);
    if (nn < 0) return e;
    p.push_back(nn);
    return nn;
  }
};

struct Placed {
  std::string name, parent;
  int node = -1;
};

// The template's sides: .L is the character's own left, up x front; in a patient's LPS frame, +x.
void sides(const Graph& g, Assignment& as, const Vec3& up, const Vec3& front, const Vec3& centre, bool lps) {
  const Vec3 left = lps ? Vec3(Vec3::UnitX()) : up.cross(front);
  for (auto* pair : {&as.arms, &as.legs})
    if ((g.w[std::size_t((*pair)[0])] - centre).dot(left) < (g.w[std::size_t((*pair)[1])] - centre).dot(left))
      std::swap((*pair)[0], (*pair)[1]);
}

// Proportions along the chains, from Rigify's human and wolf metarigs (fractions of arc length);
// the shape's own bends and narrowings refine them where it shows them.
void place_fingers(Builder& B, const std::vector<int>& p, std::size_t wr, const std::string& S, std::vector<Placed>& out);

void place_humanoid(Builder& B, Assignment& as, std::vector<Placed>& out, Vec3& up_out, Vec3& front_out, bool lps,
                    bool hands) {
  const Graph& g = B.g;
  const int P = as.pelvis;
  B.reroot(P);
  Vec3 up = unit(g.w[std::size_t(as.head)] - g.w[std::size_t(P)]);
  // Facing: the feet point forward where the legs end in feet (the leg turns at the ankle);
  // otherwise (a figure without feet) the knees stand out forward of the hip-to-ankle line.
  Vec3 feet = Vec3::Zero(), knees = Vec3::Zero();
  int with_feet = 0;
  for (int l : as.legs) {
    std::vector<int> p = g.path(P, l);
    const std::vector<double> a = B.reach(p);
    const Vec3 ankle = B.w[std::size_t(p[B.at_arc(a, 0.8 * a.back())])];
    const Vec3 shin = unit(ankle - B.w[std::size_t(p[B.at_arc(a, 0.6 * a.back())])]);
    const Vec3 foot = B.w[std::size_t(l)] - ankle;
    if (unit(foot).dot(shin) < std::cos(40 * kPi / 180)) ++with_feet;
    feet += foot - foot.dot(up) * up;
    const Vec3 top = B.w[std::size_t(p[B.at_arc(a, 0.1 * a.back())])], knee = B.w[std::size_t(p[B.at_arc(a, 0.45 * a.back())])];
    const Vec3 out_of_line = knee - 0.5 * (top + ankle);
    knees += out_of_line - out_of_line.dot(up) * up;
  }
  Vec3 fwd = with_feet == 2 || knees.norm() < 1e-9 ? feet : knees;
  if (fwd.norm() < 1e-9) fwd = up.unitOrthogonal();
  fwd = unit(fwd);
  sides(g, as, up, fwd, g.w[std::size_t(P)], lps);
  up_out = up, front_out = fwd;
  out.push_back({"pelvis", "", P});
  // Head chain from the arms' fork: the neck is where the radius falls from the chest's to the
  // neck's, the head where it rises again.
  const int C = as.chest;
  std::vector<int> neck_path = B.chain(C, as.head);
  need(neck_path, 6);
  const int tipnode = B.tip(neck_path);
  std::vector<double> a = B.reach(neck_path);
  std::vector<double> sr = B.smooth_radii(neck_path, a);
  std::size_t nmin = 0;
  for (std::size_t i = 0; i < neck_path.size(); ++i)
    if (a[i] >= 0.15 * a.back() && a[i] <= 0.7 * a.back() && (nmin == 0 || sr[i] < sr[nmin])) nmin = i;
  if (nmin == 0) nmin = B.at_arc(a, 0.45 * a.back());
  std::size_t neck = 0;
  const double mid = 0.5 * (sr[0] + sr[nmin]);
  for (std::size_t i = 0; i < nmin; ++i)
    if (sr[i] > mid) neck = i;
  std::size_t head = nmin;
  for (std::size_t i = nmin; i + 1 < neck_path.size(); ++i)
    if (sr[i] <= 1.15 * sr[nmin]) head = i;
    else break;
  neck = std::max<std::size_t>(neck, 1);
  head = std::max(head, neck + 1);
  if (head + 1 >= neck_path.size()) head = neck_path.size() - 2;
  const int neck_node = neck_path[neck], head_node = neck_path[head];
  // Spine joints at the metarig's proportions from the pelvis to the neck.
  std::vector<int> sp = B.chain(P, neck_node);
  need(sp, 5);
  std::vector<double> sa = B.reach(sp);
  const int spine = sp.at(std::max<std::size_t>(1, B.at_arc(sa, 0.23 * sa.back())));
  const int spine1 = sp.at(std::max<std::size_t>(2, B.at_arc(sa, 0.44 * sa.back())));
  const int chest = sp.at(std::min(sp.size() - 2, std::max<std::size_t>(3, B.at_arc(sa, 0.70 * sa.back()))));
  out.push_back({"spine", "pelvis", spine});
  out.push_back({"spine.1", "spine", spine1});
  out.push_back({"chest", "spine.1", chest});
  // The neck chain hangs from the chest.
  B.chain(chest, neck_node);
  out.push_back({"neck", "chest", neck_node});
  out.push_back({"head", "neck", head_node});
  out.push_back({"head.tip", "head", tipnode});
  const char* side[2] = {".L", ".R"};
  // Arms: from the chest to the fingertip. Both are measured first; the shoulders then go at the
  // mean of their reaches from the chest, so one side's skeleton quirk does not move one shoulder
  // alone (at 8 mm one had sat 74 mm farther out than the other).
  struct ArmPath {
    std::vector<int> p;
    std::vector<double> pa, pr;
    double r_arm = 0, shoulder_at = 0;
  };
  ArmPath arm_paths[2];
  for (int s = 0; s < 2; ++s) {
    ArmPath& A = arm_paths[std::size_t(s)];
    A.p = B.own_chain(chest, as.arms[std::size_t(s)], {tipnode, as.arms[std::size_t(1 - s)]});
    const std::vector<int>& p = A.p;
    need(p, 8);
    A.pa = B.reach(p);
    A.pr = B.smooth_radii(p, A.pa);
    const std::vector<double>& pa = A.pa;
    const std::vector<double>& pr = A.pr;
    // The upper arm's radius: the median over reach 0.35-0.5 of the path, clear of the trunk and
    // the deltoid and short of the elbow. Reach, not path length, so that a path wandering
    // through the fingers does not pull the window down to the forearm.
    std::vector<double> mid;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (pa[i] >= 0.35 * pa.back() && pa[i] <= 0.5 * pa.back()) mid.push_back(pr[i]);
    std::sort(mid.begin(), mid.end());
    A.r_arm = mid.empty() ? mean_radius(B.w, B.r, p, 0.3, 0.45) : mid[mid.size() / 2];
    const double trunk = 1.25 * A.r_arm;
    // Where the arm leaves the trunk: the radius coming down through 1.25 upper-arm radii, at
    // the reach where it crosses (interpolated between the nodes either side).
    std::size_t sh = 1;
    for (std::size_t i = 1; i < p.size(); ++i) {
      if (pa[i] > 0.45 * pa.back()) break;
      if (pr[i] > trunk) sh = i;
    }
    double leaves = pa[sh];
    if (sh <= 1) {
      // No trunk radius shows on the path (it runs through thin medial twigs): the arm leaves
      // where the path leaves the chest's ball.
      for (std::size_t i = 1; i < p.size(); ++i)
        if ((B.w[std::size_t(p[i])] - B.w[std::size_t(chest)]).norm() >= B.r[std::size_t(chest)]) {
          leaves = pa[i];
          break;
        }
    } else if (sh + 1 < p.size() && pr[sh + 1] < pr[sh]) {
      leaves = pa[sh] + std::clamp((pr[sh] - trunk) / (pr[sh] - pr[sh + 1]), 0.0, 1.0) * (pa[sh + 1] - pa[sh]);
    }
    // The shoulder joint lies half an upper-arm radius on, the humeral head inside the deltoid:
    // at the trunk's edge it sat 30-60 mm medial of an artist's, and a raised arm turned about
    // that point missed its wrist by 100 mm.
    A.shoulder_at = leaves + 0.5 * A.r_arm;
  }
  const double shoulder_at = 0.5 * (arm_paths[0].shoulder_at + arm_paths[1].shoulder_at);
  for (int s = 0; s < 2; ++s) {
    const std::string S = side[s];
    ArmPath& A = arm_paths[std::size_t(s)];
    std::vector<int>& p = A.p;
    const std::vector<double>& pa = A.pa;
    const std::size_t sh = std::clamp<std::size_t>(B.at_arc(pa, shoulder_at), 2, p.size() - 3);
    const std::size_t cl = std::max<std::size_t>(1, std::min(sh - 1, B.at_arc(pa, 0.15 * pa[sh])));
    // Elbow and wrist at the metarig's proportions from the shoulder to the fingertip; a bent
    // elbow is taken where it bends, on the arm (at least 0.7 upper-arm radii thick): where the
    // path turns into the fingers of a T-pose hand is no elbow (it was taken for one, 250 mm out).
    const double s0 = pa[sh], len = pa.back() - s0;
    std::vector<double> rel(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) rel[i] = (pa[i] - s0) / std::max(len, 1e-9);
    std::size_t el = B.at_arc(pa, s0 + 0.40 * len);
    double best = 30;
    for (std::size_t i = sh + 1; i + 1 < p.size(); ++i)
      if (rel[i] > 0.3 && rel[i] < 0.75 && A.pr[i] >= 0.7 * A.r_arm) {
        const double tu = B.turn(p, pa, i);
        if (tu > best) best = tu, el = i;
      }
    const double el_rel = rel[el];
    std::size_t wr = B.at_arc(pa, s0 + (el_rel + (0.745 - 0.40) * (1 - el_rel) / 0.60) * len);
    wr = clamp_to(wr, el + 1, p.size() - 1);
    el = std::max(el, sh + 1);
    out.push_back({"clavicle" + S, "chest", p.at(cl)});
    out.push_back({"shoulder" + S, "clavicle" + S, p.at(sh)});
    out.push_back({"elbow" + S, "shoulder" + S, p.at(el)});
    out.push_back({"wrist" + S, "elbow" + S, p.at(wr)});
    // The hand's tip (the last object voxel past the path's end): the hand turns about the
    // wrist, and Rigify's arm needs its hand bone.
    if (hands) {
      place_fingers(B, p, wr, S, out);
      continue;
    }
    const int hand_tip = B.tip(p);
    if (hand_tip != p.at(wr)) out.push_back({"hand" + S + ".tip", "wrist" + S, hand_tip});
  }
  for (int s = 0; s < 2; ++s) {
    const std::string S = side[s];
    std::vector<int> p = B.own_chain(P, as.legs[std::size_t(s)], {tipnode, as.legs[std::size_t(1 - s)]});
    need(p, 8);
    std::vector<double> pa = B.reach(p);
    // The hip: the thigh's axis (a line through the leg's upper part) at the pelvis' height.
    const std::size_t t0 = B.at_arc(pa, 0.15 * pa.back()), t1 = B.at_arc(pa, 0.35 * pa.back());
    const Vec3 a0 = B.w[std::size_t(p[t0])], a1 = B.w[std::size_t(p[t1])];
    const Vec3 axis = unit(a1 - a0);
    int hip = p[std::min<std::size_t>(1, p.size() - 1)];
    const double rise = (B.w[std::size_t(P)] - a0).dot(up);
    if (axis.dot(up) < -0.3) {
      const Vec3 x = a0 + axis * (rise / axis.dot(up));
      // Spliced in right below the pelvis: the nodes from there to the thigh ride with it.
      const int nn = B.splice(p, 0, x);
      if (nn != P) hip = nn;
    }
    const int tipnode = B.tip(p);
    pa = B.reach(p);
    const std::size_t hi = std::size_t(std::find(p.begin(), p.end(), hip) - p.begin());
    const double s0 = pa[hi], len = pa.back() - s0;
    // The ankle: where the foot turns forward, in the leg's last third.
    std::size_t an = B.at_arc(pa, s0 + 0.845 * len);
    double best = 35;
    for (std::size_t i = hi + 1; i + 1 < p.size(); ++i) {
      const double rr = (pa[i] - s0) / len;
      if (rr < 0.7 || rr > 0.95) continue;
      const double tu = B.turn(p, pa, i);
      if (tu > best) best = tu, an = i;
    }
    const double an_len = pa[an] - s0;
    std::size_t kn = B.at_arc(pa, s0 + 0.54 * an_len);
    best = 25;
    for (std::size_t i = hi + 1; i < an; ++i) {
      const double rr = (pa[i] - s0) / an_len;
      if (rr < 0.35 || rr > 0.8) continue;
      const double tu = B.turn(p, pa, i);
      if (tu > best) best = tu, kn = i;
    }
    kn = clamp_to(kn, hi + 1, an > hi + 1 ? an - 1 : hi + 1);
    std::size_t to = B.at_arc(pa, pa[an] + 0.6 * (pa.back() - pa[an]));
    to = clamp_to(to, an + 1, p.size() - 2);
    out.push_back({"hip" + S, "pelvis", hip});
    out.push_back({"knee" + S, "hip" + S, p.at(kn)});
    out.push_back({"ankle" + S, "knee" + S, p.at(an)});
    out.push_back({"toe" + S, "ankle" + S, p.at(to)});
    out.push_back({"toe" + S + ".tip", "toe" + S, tipnode});
  }
}

// The fingers of --detail hands, the thumb first, then across the hand from it.
constexpr const char* kFingers[5] = {"thumb", "index", "middle", "ring", "pinky"};

bool is_finger_joint(const std::string& name) {
  for (const char* f : kFingers)
    if (name.rfind(std::string(f) + ".", 0) == 0) return true;
  return false;
}

// Fingers below the wrist (--detail hands). The arm's path p runs on from the wrist p[wr] to the
// farthest fingertip: that finger is the first. Every other leaf of the tree below the wrist,
// farthest first, is a branch from where its path meets the marked paths (a junction); a branch
// that meets the first finger's path and reaches at least 0.3 of the first finger's distance
// from the wrist (and 3 voxels) is a finger, up to five. A hand shows its fingers where all
// five are found, a thumb among them; else (fingers grown together at the voxel size, a
// cartoon's four) it gets the hand tip as without --detail hands.
//  - The palm ends at the farthest junction on the first finger's path (at least 0.35 of its
//    reach from the wrist, else at 0.45, the metarig's palm): hand.L.tip.
//  - The thumb is the finger whose tip lies nearest the wrist, if that is at most 0.85 of the
//    first's; the others are index, middle, ring, pinky by their tips' distance across the hand
//    from the thumb's side (without a thumb, from the side of the first finger found).
//  - Each finger's joints: .1 its knuckle (below), .2 and .3 at 0.47 and 0.78 of its reach
//    from there (the thumb's 0.43 and 0.78: the metarig's phalanges), .tip the last object
//    voxel beyond.
void place_fingers(Builder& B, const std::vector<int>& p, std::size_t wr, const std::string& S, std::vector<Placed>& out) {
  const int wrist = p[wr];
  const std::size_t n = B.t.nodes.size();
  std::vector<std::vector<int>> kids(n);
  for (std::size_t i = 0; i < n; ++i)
    if (const int q = B.t.nodes[i].parent; q >= 0) kids[std::size_t(q)].push_back(int(i));
  std::vector<int> sub, st{wrist};
  while (!st.empty()) {
    const int u = st.back();
    st.pop_back();
    sub.push_back(u);
    for (int c : kids[std::size_t(u)]) st.push_back(c);
  }
  const Vec3 W = B.w[std::size_t(wrist)];
  auto from_wrist = [&](int node) { return (B.w[std::size_t(node)] - W).norm(); };
  std::vector<int> on_path(n, -1);  // index along p from the wrist on
  for (std::size_t i = wr; i < p.size(); ++i) on_path[std::size_t(p[i])] = int(i);
  std::vector<char> marked(n, 0);
  for (std::size_t i = wr; i < p.size(); ++i) marked[std::size_t(p[i])] = 1;
  const double first_reach = from_wrist(p.back());
  struct Finger {
    std::vector<int> nodes;  // junction, then the branch to its leaf
    double reach = 0;
    int at = -1;  // the junction's index on p
  };
  std::vector<Finger> fingers;
  std::vector<int> leaves;
  for (int u : sub)
    if (kids[std::size_t(u)].empty() && !marked[std::size_t(u)]) leaves.push_back(u);
  std::sort(leaves.begin(), leaves.end(), [&](int a, int b) { return from_wrist(a) > from_wrist(b); });
  for (int leaf : leaves) {
    std::vector<int> br;
    int u = leaf;
    while (!marked[std::size_t(u)]) br.push_back(u), u = B.parent(u);
    for (int v : br) marked[std::size_t(v)] = 1;
    Finger f;
    for (int v : br) f.reach = std::max(f.reach, (B.w[std::size_t(v)] - B.w[std::size_t(u)]).norm());
    if (f.reach < std::max(0.3 * first_reach, 3 * B.g.vox) || br.size() < 3) continue;
    // A finger that meets another finger's branch (touching fingers: the thumb's path may join
    // the index's) is re-hung from where that branch leaves the first finger's path.
    int x = u;
    while (on_path[std::size_t(x)] < 0) x = B.parent(x);
    if (x != u) B.t.nodes[std::size_t(br.back())].parent = x;
    f.at = on_path[std::size_t(x)];
    f.nodes.push_back(x);
    f.nodes.insert(f.nodes.end(), br.rbegin(), br.rend());
    fingers.push_back(f);
  }
  std::sort(fingers.begin(), fingers.end(), [](const Finger& a, const Finger& b) { return a.reach > b.reach; });
  if (fingers.size() > 4) fingers.resize(4);
  std::vector<int> hp(p.begin() + std::ptrdiff_t(wr), p.end());  // the wrist to the first fingertip
  // A hand shows its fingers where all five are found, a thumb among them; with fewer, the
  // first "finger" is fingers grown together (at 5 mm the test human's four fingers are one
  // slab, and its joints were 3-4 % off), and the hand keeps its tip alone.
  const bool thumb_shows = std::any_of(fingers.begin(), fingers.end(), [&](const Finger& f) {
    return from_wrist(f.nodes.back()) <= 0.85 * first_reach;
  });
  if (fingers.size() < 4 || !thumb_shows || hp.size() < 8) {
    const int hand_tip = B.tip(hp);
    if (hand_tip != wrist) out.push_back({"hand" + S + ".tip", "wrist" + S, hand_tip});
    return;
  }
  // The palm's end on the first finger's path.
  const std::vector<double> ha = B.reach(hp);
  int k = 0;
  for (const Finger& f : fingers) k = std::max(k, f.at - int(wr));
  if (ha[std::size_t(k)] < 0.35 * ha.back()) k = int(B.at_arc(ha, 0.45 * ha.back()));
  k = std::clamp(k, 1, int(hp.size()) - 4);
  // A finger leaving the first one's path past the palm's end would hang from the first
  // finger's joints: it is left out (only where the palm's end was clamped short of it).
  fingers.erase(std::remove_if(fingers.begin(), fingers.end(), [&](const Finger& f) { return f.at > int(wr) + k; }),
                fingers.end());
  Finger first;
  first.at = int(wr) + k;
  first.nodes.assign(hp.begin() + k, hp.end());
  fingers.insert(fingers.begin(), first);
  const int palm_end = hp[std::size_t(k)];
  out.push_back({"hand" + S + ".tip", "wrist" + S, palm_end});
  // Names: the thumb's tip nearest the wrist; the rest across the hand from it.
  auto tip_dist = [&](const Finger& f) { return from_wrist(f.nodes.back()); };
  std::size_t thumb = 0;
  for (std::size_t i = 1; i < fingers.size(); ++i)
    if (tip_dist(fingers[i]) < tip_dist(fingers[thumb])) thumb = i;
  const bool has_thumb = fingers.size() >= 2 && tip_dist(fingers[thumb]) <= 0.85 * tip_dist(fingers[0]);
  Vec3 mean = Vec3::Zero();
  for (const Finger& f : fingers) mean += B.w[std::size_t(f.nodes.back())];
  const Vec3 along = unit(mean / double(fingers.size()) - W);
  const std::size_t side_of = has_thumb ? thumb : 1 % fingers.size();
  Vec3 across = B.w[std::size_t(fingers[side_of].nodes.back())] - W;
  across = unit(across - across.dot(along) * along);
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < fingers.size(); ++i)
    if (!has_thumb || i != thumb) order.push_back(i);
  auto across_of = [&](std::size_t i) { return (B.w[std::size_t(fingers[i].nodes.back())] - W).dot(across); };
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return across_of(a) > across_of(b); });
  std::vector<std::pair<std::size_t, std::string>> named;
  if (has_thumb) named.push_back({thumb, kFingers[0]});
  for (std::size_t i = 0; i < order.size() && i < 4; ++i) named.push_back({order[i], kFingers[i + 1]});
  for (auto& [i, name] : named) {
    Finger& f = fingers[i];
    // Its parent joint: the hand's tip where the finger leaves the first finger's path at or
    // past the palm's end, else the wrist.
    const std::string parent = f.at >= int(wr) + k ? "hand" + S + ".tip" : "wrist" + S;
    std::vector<int>& fn = f.nodes;  // fn[0] is the junction
    // The knuckle: the thumb's first node of its own; another finger's first node at 0.56 of
    // the first finger's distance from the wrist (the metarig's knuckles, 111-116 mm of a
    // middle finger's 203), where its branch leaves the palm nearer the wrist.
    const bool th = name == kFingers[0];
    std::size_t j1 = 1;
    if (!th)
      while (j1 + 3 < fn.size() && from_wrist(fn[j1]) < 0.56 * first_reach) ++j1;
    std::vector<int> own(fn.begin() + std::ptrdiff_t(j1), fn.end());
    const std::vector<double> fa = B.reach(own);
    std::size_t j2 = j1 + std::max<std::size_t>(1, B.at_arc(fa, (th ? 0.43 : 0.47) * fa.back()));
    std::size_t j3 = j1 + std::max<std::size_t>(j2 - j1 + 1, B.at_arc(fa, 0.78 * fa.back()));
    if (j3 >= fn.size()) continue;
    const std::string base = name + S;
    out.push_back({base + ".1", parent, fn[j1]});
    out.push_back({base + ".2", base + ".1", fn[j2]});
    out.push_back({base + ".3", base + ".2", fn[j3]});
    const int t = B.tip(fn);
    if (t != fn[j3]) out.push_back({base + ".tip", base + ".3", t});
  }
}

void place_quadruped(Builder& B, Assignment& as, std::vector<Placed>& out, Vec3& up_out, Vec3& front_out, bool lps) {
  const Graph& g = B.g;
  const int P = as.pelvis, C = as.chest;
  B.reroot(P);
  Vec3 down = Vec3::Zero();
  for (int f : as.arms) down += unit(g.w[std::size_t(f)] - g.w[std::size_t(C)]);
  for (int h : as.legs) down += unit(g.w[std::size_t(h)] - g.w[std::size_t(P)]);
  const Vec3 up = unit(-down);
  Vec3 fwd = g.w[std::size_t(C)] - g.w[std::size_t(P)];
  fwd = unit(fwd - fwd.dot(up) * up);
  sides(g, as, up, fwd, 0.5 * (g.w[std::size_t(P)] + g.w[std::size_t(C)]), lps);
  up_out = up, front_out = fwd;
  out.push_back({"pelvis", "", P});
  // Neck and head on the path from the front legs' fork to the head's end: the neck where the
  // radius falls from the chest's, the head at the wolf's proportion from there to the tip, or
  // where the radius rises again past a narrowing.
  std::vector<int> np = B.chain(C, as.head);
  need(np, 6);
  const int tipnode = B.tip(np);
  std::vector<double> na = B.reach(np);
  std::vector<double> nr = B.smooth_radii(np, na);
  std::size_t nk = 1;
  {
    const double r_neck = mean_radius(B.w, B.r, np, 0.35, 0.6);
    for (std::size_t i = 1; i + 3 < np.size() && na[i] < 0.5 * na.back(); ++i)
      if (nr[i] > 1.2 * r_neck) nk = i;
  }
  nk = clamp_to<std::size_t>(nk, 1, np.size() - 3);
  std::size_t hd = B.at_arc(na, na[nk] + 0.43 * (na.back() - na[nk]));
  hd = clamp_to(hd, nk + 1, np.size() - 2);
  const int neck_node = np.at(nk);
  // Spine and chest at the wolf's proportions from the pelvis to the neck.
  std::vector<int> sp = B.chain(P, neck_node);
  need(sp, 5);
  std::vector<double> sa = B.reach(sp);
  const std::size_t ci = clamp_to<std::size_t>(B.at_arc(sa, 0.66 * sa.back()), 2, sp.size() - 2);
  const std::size_t si = clamp_to<std::size_t>(B.at_arc(sa, 0.37 * sa.back()), 1, ci - 1);
  const int spine = sp.at(si), chest = sp.at(ci);
  out.push_back({"spine", "pelvis", spine});
  out.push_back({"chest", "spine", chest});
  B.chain(chest, neck_node);
  out.push_back({"neck", "chest", neck_node});
  out.push_back({"head", "neck", np.at(hd)});
  out.push_back({"head.tip", "head", tipnode});
  const char* side[2] = {".L", ".R"};
  // Legs: three bends (a quadruped stands on bent legs), else the metarig's proportions.
  std::vector<int> others{tipnode, as.arms[0], as.arms[1], as.legs[0], as.legs[1]};
  if (as.tail >= 0) others.push_back(as.tail);
  auto leg = [&](int from, int end, const std::string& S, bool front) {
    std::vector<int> p = B.own_chain(from, end, others);
    need(p, 8);
    std::vector<double> pa = B.reach(p);
    std::vector<double> pr = B.smooth_radii(p, pa);
    const double r_leg = front ? mean_radius(B.w, B.r, p, 0.35, 0.6) : mean_radius(B.w, B.r, p, 0.2, 0.4);
    std::size_t top = 1;
    for (std::size_t i = 1; i < p.size(); ++i) {
      if (pa[i] > 0.4 * pa.back()) break;
      if (pr[i] > 1.25 * r_leg) top = i;
    }
    top = clamp_to<std::size_t>(top, 1, p.size() - 4);
    // The hip or shoulder lies up the leg's axis from where the leg leaves the trunk, towards
    // the spine (the wolf's: a fifth of the way from the spine's height for the hip, three
    // fifths for the shoulder).
    int top_node = p[top];
    {
      const std::size_t a1 = B.at_arc(pa, pa[top] + 0.25 * (pa.back() - pa[top]));
      const Vec3 axis = unit(B.w[std::size_t(p[top])] - B.w[std::size_t(p[a1])]);
      const double h_spine = B.w[std::size_t(from)].dot(up), h_top = B.w[std::size_t(p[top])].dot(up);
      const double want = h_spine - (front ? 0.6 : 0.2) * (h_spine - h_top);
      // A hind leg's top is found high in the pelvis, near the midline: its hip is the thigh's
      // middle raised to just below the spine (the wolf's: 7 % of the leg's length below it).
      const std::size_t mid = B.at_arc(pa, 0.3 * pa.back());
      const Vec3 thigh = B.w[std::size_t(p[mid])];
      const Vec3 hind_hip = thigh + up * (h_spine - 0.07 * pa.back() - thigh.dot(up));
      if (!front && p.size() > 3) {
        const int nn = B.splice(p, 0, hind_hip);
        if (nn != from) {
          top_node = nn;
          pa = B.reach(p);
          pr = B.smooth_radii(p, pa);
          top = 1;
        }
      } else if (axis.dot(up) > 0.3 && want > h_top) {
        const Vec3 x = B.w[std::size_t(p[top])] + axis * ((want - h_top) / axis.dot(up));
        const int nn = B.splice(p, 0, x);
        if (nn != from) {
          top_node = nn;
          pa = B.reach(p);
          pr = B.smooth_radii(p, pa);
          top = 1;
        }
      }
    }
    // Progress down the leg from its top joint: the running maximum of the distance from it,
    // from the path's last node inside the top's ball on (a path from the spine may run on
    // through the trunk after the spliced top, and come back). The wolf's fractions below are
    // of that distance; measured from the spine instead, the trunk's part of the path had set
    // every leg joint too low (a wolf's elbows 60-110 mm, the horse's joints 7 %).
    std::vector<double> la(p.size(), 0.0);
    {
      const Vec3 at = B.w[std::size_t(p[top])];
      std::size_t start = top;
      for (std::size_t i = top; i < p.size() / 2; ++i)
        if ((B.w[std::size_t(p[i])] - at).norm() <= B.r[std::size_t(p[top])]) start = i;
      for (std::size_t i = start + 1; i < p.size(); ++i) la[i] = std::max(la[i - 1], (B.w[std::size_t(p[i])] - at).norm());
    }
    const double s0 = la[top], len = la.back() - s0;
    auto frac = [&](double f) { return B.at_arc(la, s0 + f * len); };
    // Fractions of the wolf's legs from the top joint to the toe's tip.
    const double f1 = front ? 0.37 : 0.33, f2 = front ? 0.74 : 0.70, f3 = front ? 0.90 : 0.90;
    auto refine = [&](std::size_t at, double lo, double hi) {
      double best = 20;
      for (std::size_t i = top + 1; i + 1 < p.size(); ++i) {
        const double rr = (la[i] - s0) / std::max(len, 1e-9);
        if (rr < lo || rr > hi) continue;
        const double tu = B.turn(p, pa, i);
        if (tu > best) best = tu, at = i;
      }
      return at;
    };
    std::size_t j1 = refine(frac(f1), f1 - 0.12, f1 + 0.12);
    std::size_t j2 = refine(frac(f2), f2 - 0.1, f2 + 0.08);
    std::size_t j3 = frac(f3);
    j1 = clamp_to(j1, top + 1, p.size() - 3);
    j2 = clamp_to(j2, j1 + 1, p.size() - 2);
    j3 = clamp_to(j3, j2 + 1, p.size() - 1);
    if (front) {
      out.push_back({"shoulder" + S, "chest", top_node});
      out.push_back({"elbow" + S, "shoulder" + S, p.at(j1)});
      out.push_back({"wrist" + S, "elbow" + S, p.at(j2)});
      out.push_back({"front_toe" + S, "wrist" + S, p.at(j3)});
      const int paw_tip = B.tip(p);
      if (paw_tip != p.at(j3)) out.push_back({"front_toe" + S + ".tip", "front_toe" + S, paw_tip});
    } else {
      out.push_back({"hip" + S, "pelvis", top_node});
      out.push_back({"knee" + S, "hip" + S, p.at(j1)});
      out.push_back({"ankle" + S, "knee" + S, p.at(j2)});
      out.push_back({"toe" + S, "ankle" + S, p.at(j3)});
      const int paw_tip = B.tip(p);
      if (paw_tip != p.at(j3)) out.push_back({"toe" + S + ".tip", "toe" + S, paw_tip});
    }
  };
  for (int s = 0; s < 2; ++s) leg(chest, as.arms[std::size_t(s)], side[s], true);
  for (int s = 0; s < 2; ++s) leg(P, as.legs[std::size_t(s)], side[s], false);
  if (as.tail >= 0) {
    std::vector<int> p = B.own_chain(P, as.tail, others);
    if (p.size() < 4) return;
    std::vector<double> pa = B.reach(p);
    const int n = clamp_to(int(pa.back() / std::max(1e-9, 0.12 * g.dist(P, C))), 2, 8);
    std::string prev = "pelvis";
    std::size_t last = 0;
    for (int k = 0; k < n; ++k) {
      std::size_t at = std::max(last + 1, B.at_arc(pa, (k + (k == 0 ? 0.3 : 0.0)) * pa.back() / n));
      if (k == 0) at = std::max<std::size_t>(1, B.at_arc(pa, 0.15 * pa.back()));
      if (at + 1 >= p.size()) break;
      const std::string name = k == 0 ? "tail" : "tail." + std::to_string(k);
      out.push_back({name, prev, p.at(at)});
      prev = name;
      last = at;
    }
    if (last + 1 < p.size()) out.push_back({"tail.tip", prev, p.back()});
  }
}

}  // namespace

TemplateOutcome fit_template(SkeletonTree& t, Bridged& b, const RestObject* obj, const RigOptions& opt,
                             Progress& progress) {
  TemplateOutcome res;
  const Graph g(t, b.cut);
  std::vector<RigTemplate> tried;
  if (opt.templ == RigTemplate::automatic) tried = {RigTemplate::humanoid, RigTemplate::quadruped};
  else tried = {opt.templ};
  struct Try {
    RigTemplate templ = RigTemplate::none;
    Assignment as{};
    std::string why{};
  };
  std::vector<Try> fits;
  for (RigTemplate tp : tried) {
    const std::vector<std::pair<int, bool>> counts =
        tp == RigTemplate::humanoid ? std::vector<std::pair<int, bool>>{{5, false}}
                                    : std::vector<std::pair<int, bool>>{{6, true}, {5, false}};
    Try best;
    best.templ = tp;
    for (const auto& [K, tail] : counts) {
      // A quadruped is fitted without a tail only where no tail fits: with five ends the sixth,
      // however long, goes unassigned, and its fit can cost less than the whole body's (a noisy
      // wolf's tail fitted as its head, the head left out).
      if (!tail && tp == RigTemplate::quadruped && best.as.cost < 1e300) break;
      const Ends e = prominent_ends(g, K, progress);
      std::string why;
      if (int(e.ends.size()) < K) {
        why = "the shape has only " + std::to_string(e.ends.size()) + " limb-like ends, and the " +
              std::string(to_string(tp)) + " template needs " + std::to_string(K) +
              (tp == RigTemplate::humanoid ? " (a head, two arms, two legs)" : " (a head, four legs" + std::string(tail ? ", a tail)" : ")"));
      } else {
        const double weakest = *std::min_element(e.reach.begin(), e.reach.end());
        if (e.next > 0.5 * weakest) {
          why = "the shape has more limb-like ends than the " + std::string(to_string(tp)) + " template's " +
                std::to_string(K) + " (the next reaches " + std::to_string(int(std::lround(e.next))) + " mm, the weakest kept " +
                std::to_string(int(std::lround(weakest))) + " mm)";
        }
      }
      if (why.empty()) {
        Assignment as = best_assignment(g, tp, e.ends, tail);
        if (as.cost >= 1e300) why = "no assignment of its ends to the " + std::string(to_string(tp)) + " template";
        else if (!as.broken.empty())
          why = "no " + as.broken + " fit the " + std::string(to_string(tp)) + " template";
        else if (best.as.cost >= 1e300 || as.cost < best.as.cost) {
          best.as = as;
          best.why.clear();
          continue;
        }
      }
      if (best.as.cost >= 1e300 && best.why.empty()) best.why = why;
    }
    fits.push_back(best);
  }
  const Try* pick = nullptr;
  for (const Try& f : fits)
    if (f.as.cost < 1e300 && (!pick || f.as.cost < pick->as.cost)) pick = &f;
  if (!pick) {
    std::string why;
    for (const Try& f : fits) why += (why.empty() ? "" : "; ") + f.why;
    res.why = why;
    return res;
  }
  // Build on copies: the tree changes only when the rig is made.
  SkeletonTree work = t;
  Bridged wb;
  wb.cut = b.cut;
  Builder B(work, wb, g, obj);
  Assignment as = pick->as;
  std::vector<Placed> placed;
  Vec3 up, front;
  try {
    if (pick->templ == RigTemplate::humanoid) place_humanoid(B, as, placed, up, front, opt.patient_frame, opt.hands);
    else place_quadruped(B, as, placed, up, front, opt.patient_frame);
  } catch (const TooShort&) {
    res.why = "the " + std::string(to_string(pick->templ)) + " template's chains are too short for its joints";
    return res;
  } catch (const std::out_of_range&) {
    res.why = "the " + std::string(to_string(pick->templ)) + " template's chains are too short for its joints";
    return res;
  }
  // Every joint distinct, each below its parent joint.
  std::map<std::string, int> node_of;
  std::vector<char> taken(work.nodes.size(), 0);
  for (const Placed& p : placed) {
    if (p.node < 0 || taken[std::size_t(p.node)]) {
      res.why = "the " + std::string(to_string(pick->templ)) + " template's joint '" + p.name + "' found no place of its own";
      return res;
    }
    taken[std::size_t(p.node)] = 1;
    node_of[p.name] = p.node;
  }
  for (const Placed& p : placed) {
    int u = work.nodes[std::size_t(p.node)].parent;
    while (u >= 0 && !taken[std::size_t(u)]) u = work.nodes[std::size_t(u)].parent;
    const int want = p.parent.empty() ? -1 : node_of[p.parent];
    if (u != want) {
      res.why = "the " + std::string(to_string(pick->templ)) + " template's joint '" + p.name + "' does not hang from '" +
                p.parent + "' in the tree";
      return res;
    }
  }
  // The budget is the body's: fingers (--detail hands) come on top.
  const auto body = std::count_if(placed.begin(), placed.end(), [](const Placed& p) { return !is_finger_joint(p.name); });
  if (int(body) - 1 > opt.bones) {
    res.why = "the " + std::string(to_string(pick->templ)) + " template needs " + std::to_string(body - 1) +
              " bones and --bones allows " + std::to_string(opt.bones);
    return res;
  }
  wb.nodes = std::move(work.nodes);
  std::vector<int> new_id;
  renumber(work, wb, &new_id);
  // Joints in node order, parents first.
  std::vector<std::pair<int, const Placed*>> order;
  for (const Placed& p : placed) order.push_back({new_id[std::size_t(p.node)], &p});
  std::sort(order.begin(), order.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::map<std::string, int> index;
  TreeRig rig;
  rig.significance = opt.significance;
  rig.bones = opt.bones;
  rig.bend = opt.bend;
  rig.blend = opt.blend;
  for (const auto& [node, p] : order) {
    RigJoint j;
    j.name = p->name;
    j.node = node;
    j.parent = p->parent.empty() ? -1 : index.at(p->parent);
    index[p->name] = int(rig.joints.size());
    rig.joints.push_back(j);
  }
  // Other pieces' roots are roots of their own.
  for (std::size_t k = 1; k < work.roots.size(); ++k) {
    RigJoint j;
    j.name = "root_" + std::to_string(k + 1);
    j.kind = "root";
    j.node = work.roots[k];
    rig.joints.push_back(j);
  }
  std::stable_sort(rig.joints.begin(), rig.joints.end(), [](const RigJoint& x, const RigJoint& y) { return x.node < y.node; });
  // Parent indices after the sort.
  std::map<int, int> at_node;
  for (std::size_t q = 0; q < rig.joints.size(); ++q) at_node[rig.joints[q].node] = int(q);
  std::vector<int> kids(rig.joints.size(), 0);
  for (auto& j : rig.joints) {
    if (j.kind == "root") continue;
    const auto it = std::find_if(placed.begin(), placed.end(), [&](const Placed& p) { return p.name == j.name; });
    j.parent = it->parent.empty() ? -1 : at_node[new_id[std::size_t(node_of[it->parent])]];
    if (j.parent >= 0) ++kids[std::size_t(j.parent)];
  }
  for (std::size_t q = 0; q < rig.joints.size(); ++q) {
    RigJoint& j = rig.joints[q];
    if (j.parent < 0) j.kind = "root";
    else j.kind = kids[q] == 0 ? "end" : kids[q] == 1 ? "bend" : "branch";
  }
  t = std::move(work);
  b.cut = std::move(wb.cut);
  b.nodes.clear();
  res.fitted = true;
  res.templ = std::string(to_string(pick->templ));
  res.cost = pick->as.cost;
  res.up = up, res.front = front, res.left = up.cross(front);
  if (opt.patient_frame) {
    // Left is the patient's (+x), across up; front follows (left = up x front).
    const Vec3 x = Vec3::UnitX() - Vec3::UnitX().dot(up) * up;
    if (x.norm() > 1e-9) res.left = x.normalized(), res.front = res.left.cross(up);
    res.frame_source = "lps";
  }
  res.rig = std::move(rig);
  return res;
}

}  // namespace rig_detail
}  // namespace voxrig
