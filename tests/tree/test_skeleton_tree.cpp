#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <array>
#include <numeric>
#include <optional>
#include <set>
#include <random>

#include "testing.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

using namespace voxrig;

namespace {
double total(const std::vector<WeightedEdge>& e) {
  double t = 0;
  for (const auto& x : e) t += x.w;
  return t;
}

// Random points on a lattice (many equal weights) or in a continuum.
MstPoints random_points(int n, unsigned seed, bool lattice, int extent = 20) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> c(0, extent - 1), d(3, 30);
  std::uniform_real_distribution<double> u(0, extent);
  MstPoints p;
  for (int i = 0; i < n; ++i) {
    p.position.push_back(lattice ? Vec3(c(rng), c(rng), c(rng)) : Vec3(u(rng), u(rng), u(rng)));
    p.dt.push_back(d(rng));
  }
  return p;
}

bool spans_without_cycle(int n, const std::vector<WeightedEdge>& e) {
  if (int(e.size()) != n - 1) return false;
  std::vector<int> p(static_cast<std::size_t>(n));
  std::iota(p.begin(), p.end(), 0);
  auto find = [&](int x) {
    while (p[std::size_t(x)] != x) x = p[std::size_t(x)] = p[std::size_t(p[std::size_t(x)])];
    return x;
  };
  for (const auto& x : e) {
    const int a = find(x.u), b = find(x.v);
    if (a == b) return false;
    p[std::size_t(a)] = b;
  }
  return true;
}
}  // namespace

TEST(Mst, WeightEqualsPrimOnRandomPoints) {
  for (unsigned seed = 1; seed <= 8; ++seed)
    for (double alpha : {0.0, 0.5, 0.9, 1.0}) {
      const bool lattice = seed % 2 == 0;
      const auto pts = random_points(150 + 40 * int(seed), seed, lattice);
      const auto fast = minimum_spanning_forest(pts, alpha);
      const auto ref = prim_complete_graph(pts, alpha);
      SCOPED_TRACE(testing::Message() << "seed " << seed << " alpha " << alpha);
      EXPECT_TRUE(spans_without_cycle(int(pts.position.size()), fast));
      EXPECT_NEAR(total(fast), total(ref), 1e-9 * std::max(1.0, total(ref)));
      // The order (W, min id, max id) is strict, so the tree itself is unique.
      ASSERT_EQ(fast.size(), ref.size());
      for (std::size_t i = 0; i < fast.size(); ++i) {
        EXPECT_EQ(fast[i].u, ref[i].u);
        EXPECT_EQ(fast[i].v, ref[i].v);
      }
    }
}

TEST(Mst, ClusteredPointsFarApart) {
  // Two dense clusters 200 voxels apart: the heaviest edge is long, as between skeleton pieces.
  MstPoints p = random_points(300, 3, true, 8);
  const MstPoints q = random_points(300, 4, true, 8);
  for (std::size_t i = 0; i < q.position.size(); ++i) {
    p.position.push_back(q.position[i] + Vec3(200, 0, 0));
    p.dt.push_back(q.dt[i]);
  }
  const auto fast = minimum_spanning_forest(p, 0.9);
  EXPECT_TRUE(spans_without_cycle(600, fast));
  EXPECT_NEAR(total(fast), total(prim_complete_graph(p, 0.9)), 1e-9 * total(fast));
}

TEST(Mst, IdenticalForAnyThreadCount) {
  const auto pts = random_points(3000, 11, true, 30);
  std::vector<WeightedEdge> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = minimum_spanning_forest(pts, 0.9);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = minimum_spanning_forest(pts, 0.9);
  }
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].u, two[i].u);
    EXPECT_EQ(one[i].v, two[i].v);
  }
}

// Skeleton-like lattice points: short chains and blobs of voxels with gaps of one to four steps
// between them, as a thinness test leaves them. Each point first reads its 26 lattice neighbours
// and searches only when none of them settles it; the tree must still be Prim's, edge for edge,
// on isotropic and anisotropic lattices, with repeated points, with culling, and where a single
// point off the lattice turns the neighbour pass off.
TEST(Mst, LatticeNeighbourPassEqualsPrimOnGappySkeletons) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> step(-1, 1), gap(2, 5), len(1, 12), d(3, 30);
    std::vector<Vec3> idx;
    std::vector<double> dt;
    Vec3 at(0, 0, 0);
    while (idx.size() < 400) {
      for (int k = len(rng); k > 0; --k) {  // a chain of neighbouring voxels
        at += Vec3(step(rng), step(rng), step(rng));
        idx.push_back(at), dt.push_back(d(rng));
      }
      at += Vec3(gap(rng), step(rng) * gap(rng), step(rng));  // then a gap
    }
    idx.push_back(idx[7]), dt.push_back(dt[7] + 3);  // a repeated point
    const Vec3 spacings[] = {Vec3(1, 1, 1), Vec3(0.8, 1.0, 1.25)};
    for (const Vec3& sp : spacings)
      for (const bool off : {false, true})
        for (const std::optional<double> cull : {std::optional<double>{}, std::optional<double>{3.5}})
          for (const double alpha : {0.9, 0.5, 1.0}) {
            MstPoints p;
            for (const Vec3& v : idx) p.position.push_back(v.cwiseProduct(sp));
            p.dt = dt;
            if (off) p.position[3].x() += 0.37;  // off the lattice
            SCOPED_TRACE(testing::Message() << "seed " << seed << " spacing " << sp.transpose() << " off " << off
                                            << " cull " << cull.value_or(0) << " alpha " << alpha);
            const auto fast = minimum_spanning_forest(p, alpha, cull);
            std::vector<WeightedEdge> ref;
            if (!cull) {
              ref = prim_complete_graph(p, alpha);
            } else {  // Kruskal on the pairs within the cull distance
              std::vector<WeightedEdge> all;
              const int n = int(p.position.size());
              for (int u = 0; u < n; ++u)
                for (int v = u + 1; v < n; ++v)
                  if ((p.position[std::size_t(u)] - p.position[std::size_t(v)]).norm() <= *cull)
                    all.push_back({u, v, edge_weight(p, alpha, u, v)});
              std::sort(all.begin(), all.end(), [](const WeightedEdge& a, const WeightedEdge& b) {
                return a.w != b.w ? a.w < b.w : (a.u != b.u ? a.u < b.u : a.v < b.v);
              });
              std::vector<int> up(static_cast<std::size_t>(n));
              std::iota(up.begin(), up.end(), 0);
              auto find = [&](int x) {
                while (up[std::size_t(x)] != x) x = up[std::size_t(x)] = up[std::size_t(up[std::size_t(x)])];
                return x;
              };
              for (const auto& e : all)
                if (find(e.u) != find(e.v)) up[std::size_t(find(e.u))] = find(e.v), ref.push_back(e);
              std::sort(ref.begin(), ref.end(), [](const WeightedEdge& a, const WeightedEdge& b) {
                return a.u != b.u ? a.u < b.u : a.v < b.v;
              });
            }
            ASSERT_EQ(fast.size(), ref.size());
            for (std::size_t i = 0; i < fast.size(); ++i) {
              EXPECT_EQ(fast[i].u, ref[i].u);
              EXPECT_EQ(fast[i].v, ref[i].v);
            }
          }
  }
}

TEST(Mst, CullingLeavesAForestOfTheShortEdges) {
  MstPoints p;
  for (int i = 0; i < 5; ++i) p.position.push_back(Vec3(i, 0, 0)), p.dt.push_back(3);
  for (int i = 0; i < 5; ++i) p.position.push_back(Vec3(50 + i, 0, 0)), p.dt.push_back(3);
  EXPECT_EQ(minimum_spanning_forest(p, 0.9).size(), 9u);
  const auto culled = minimum_spanning_forest(p, 0.9, 5.0);
  EXPECT_EQ(culled.size(), 8u);
  for (const auto& e : culled) EXPECT_LE((p.position[std::size_t(e.u)] - p.position[std::size_t(e.v)]).norm(), 5.0);
}

TEST(SkeletonTree, RootIdsAndParents) {
  Skeleton s;
  s.grid = fixtures::dims(10, 10, 10);
  // Raster order; two voxels share the largest DT: the first in (k,j,i) order is the root.
  s.voxels = {{{1, 1, 1}, 3, 0, false}, {{2, 1, 1}, 9, 0, false}, {{3, 1, 1}, 6, 0, false},
              {{2, 2, 1}, 9, 0, false}, {{5, 5, 5}, 4, 0, false}};
  const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9});
  EXPECT_EQ(t.root, 0);
  EXPECT_EQ(t.nodes[0].voxel, (Index3{2, 1, 1}));
  EXPECT_EQ(t.nodes[0].parent, -1);
  EXPECT_EQ(t.components(), 1u);
  for (std::size_t i = 1; i < t.nodes.size(); ++i) {
    EXPECT_GE(t.nodes[i].parent, 0);
    EXPECT_LT(t.nodes[i].parent, int(i));  // breadth-first ids
  }
  for (const auto& n : t.nodes) EXPECT_EQ(n.position, Vec3(n.voxel[0], n.voxel[1], n.voxel[2]));
}

TEST(SkeletonTree, InsectTreeSpansAndIsDeterministic) {
  const Insect in = generate_insect();
  const Skeleton s = extract_skeleton(in.mask, {.thinness = 2.0});
  const SkeletonTree a = build_skeleton_tree(s, {.alpha = 0.9});
  const SkeletonTree b = build_skeleton_tree(s, {.alpha = 0.9});
  ASSERT_EQ(a.nodes.size(), s.voxels.size());
  EXPECT_EQ(a.components(), 1u);
  int roots = 0;
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    roots += a.nodes[i].parent < 0;
    EXPECT_EQ(a.nodes[i].parent, b.nodes[i].parent);
    EXPECT_EQ(a.nodes[i].voxel, b.nodes[i].voxel);
  }
  EXPECT_EQ(roots, 1);
  const auto ref = prim_complete_graph(mst_points(s), 0.9);
  EXPECT_NEAR(a.total_weight, total(ref), 1e-9 * a.total_weight);
  // Root: the largest DT.
  for (const auto& n : a.nodes) EXPECT_LE(n.dt, a.nodes[0].dt);
}

TEST(SkeletonTree, CulledForestSaysSo) {
  const Insect in = generate_insect();
  const Skeleton s = extract_skeleton(in.mask, {.thinness = 2.6});
  const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9, .cull_distance = 1.5});
  EXPECT_GT(t.components(), 1u);
  int roots = 0;
  for (const auto& n : t.nodes) roots += n.parent < 0;
  EXPECT_EQ(std::size_t(roots), t.components());
}

TEST(SkeletonTree, BadOptions) {
  Skeleton s;
  s.grid = fixtures::dims(4, 4, 4);
  s.voxels = {{{1, 1, 1}, 3, 0, false}};
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = 1.5}), InvalidArgument);
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = -0.01}), InvalidArgument);
  EXPECT_THROW(build_skeleton_tree(s, {.alpha = 0.9, .cull_distance = -1.0}), InvalidArgument);
  Skeleton empty;
  empty.grid = s.grid;
  EXPECT_THROW(build_skeleton_tree(empty), InvalidData);
  EXPECT_EQ(build_skeleton_tree(s).nodes.size(), 1u);
}

TEST(SkeletonTree, AnisotropicSpacingUsesMillimetres) {
  Skeleton s;
  s.grid = fixtures::dims(10, 10, 10);
  s.grid.spacing = {1.0, 1.0, 4.0};
  // Node 0 has two candidates: one voxel away in z (4 mm) or two voxels in x (2 mm).
  s.voxels = {{{2, 2, 2}, 9, 0, false}, {{4, 2, 2}, 9, 0, false}, {{2, 2, 3}, 9, 0, false}};
  const MstPoints p = mst_points(s);
  EXPECT_DOUBLE_EQ((p.position[0] - p.position[2]).norm(), 4.0);
  const auto e = minimum_spanning_forest(p, 1.0);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].u, 0);
  EXPECT_EQ(e[0].v, 1);  // the 2 mm edge
}

namespace {
// The tree by definition, brute force: Prim's MST on the complete graph under the strict edge
// order (W, then the smaller, then the larger input index), long edges left out when culling;
// each component's root the voxel of largest DT, ties to the smaller input (raster) index;
// components ordered by their roots' (DT desc, index asc); ids breadth-first from each root,
// neighbours in increasing input index. Returns, per new id, (input index, parent new id).
std::vector<std::pair<int, int>> reference_tree(const Skeleton& s, double alpha, std::optional<double> cull) {
  const MstPoints p = mst_points(s);
  const int n = int(p.position.size());
  std::vector<std::vector<int>> adj(static_cast<std::size_t>(n));
  // Kruskal over every pair in the strict order: O(n^2 log n), fine for a few hundred points.
  struct E {
    double w;
    int a, b;
  };
  std::vector<E> edges;
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b) {
      if (cull && (p.position[std::size_t(a)] - p.position[std::size_t(b)]).norm() > *cull) continue;
      edges.push_back({edge_weight(p, alpha, a, b), a, b});
    }
  std::sort(edges.begin(), edges.end(), [](const E& x, const E& y) {
    return x.w != y.w ? x.w < y.w : x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  std::vector<int> uf(static_cast<std::size_t>(n));
  std::iota(uf.begin(), uf.end(), 0);
  auto find = [&](int x) {
    while (uf[std::size_t(x)] != x) x = uf[std::size_t(x)] = uf[std::size_t(uf[std::size_t(x)])];
    return x;
  };
  for (const E& e : edges)
    if (find(e.a) != find(e.b)) {
      uf[std::size_t(find(e.a))] = find(e.b);
      adj[std::size_t(e.a)].push_back(e.b), adj[std::size_t(e.b)].push_back(e.a);
    }
  for (auto& a : adj) std::sort(a.begin(), a.end());
  std::vector<int> roots;
  std::vector<char> seen(static_cast<std::size_t>(n), 0);
  for (int i = 0; i < n; ++i) {
    if (seen[std::size_t(i)]) continue;
    std::vector<int> comp{i};
    seen[std::size_t(i)] = 1;
    for (std::size_t h = 0; h < comp.size(); ++h)
      for (int v : adj[std::size_t(comp[h])])
        if (!seen[std::size_t(v)]) seen[std::size_t(v)] = 1, comp.push_back(v);
    int best = comp[0];
    for (int u : comp)
      if (s.voxels[std::size_t(u)].dt > s.voxels[std::size_t(best)].dt ||
          (s.voxels[std::size_t(u)].dt == s.voxels[std::size_t(best)].dt && u < best))
        best = u;
    roots.push_back(best);
  }
  std::stable_sort(roots.begin(), roots.end(), [&](int a, int b) {
    return s.voxels[std::size_t(a)].dt != s.voxels[std::size_t(b)].dt ? s.voxels[std::size_t(a)].dt > s.voxels[std::size_t(b)].dt : a < b;
  });
  std::vector<std::pair<int, int>> out;
  std::vector<int> id(static_cast<std::size_t>(n), -1);
  for (int r : roots) {
    std::size_t head = out.size();
    id[std::size_t(r)] = int(out.size());
    out.push_back({r, -1});
    while (head < out.size()) {
      const int u = out[head].first, uid = int(head);
      ++head;
      for (int v : adj[std::size_t(u)])
        if (id[std::size_t(v)] < 0) id[std::size_t(v)] = int(out.size()), out.push_back({v, uid});
    }
  }
  return out;
}

Skeleton random_skeleton(unsigned seed, int count) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> c(0, 19), d(3, 6);  // few DT values: many ties
  std::set<std::array<int, 3>> cells;  // (k, j, i): raster order
  while (int(cells.size()) < count) cells.insert({c(rng), c(rng), c(rng)});
  Skeleton s;
  s.grid = fixtures::dims(20, 20, 20);
  for (const auto& [k, j, i] : cells) s.voxels.push_back({{i, j, k}, double(3 * d(rng)), 0, false});
  return s;
}
}  // namespace

TEST(SkeletonTree, RootTieBreakIdsAndCulledForestEqualTheBruteForceReference) {
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Skeleton s = random_skeleton(seed, 150 + 40 * int(seed));
    for (const std::optional<double> cull : {std::optional<double>{}, std::optional<double>{2.5}}) {
      const SkeletonTree t = build_skeleton_tree(s, {.alpha = 0.9, .cull_distance = cull});
      const auto ref = reference_tree(s, 0.9, cull);
      ASSERT_EQ(t.nodes.size(), ref.size());
      for (std::size_t i = 0; i < ref.size(); ++i) {
        ASSERT_EQ(t.nodes[i].voxel, s.voxels[std::size_t(ref[i].first)].voxel) << "seed " << seed << " id " << i;
        ASSERT_EQ(t.nodes[i].parent, ref[i].second) << "seed " << seed << " id " << i;
      }
      if (cull) {
        EXPECT_GT(t.components(), 1u) << "seed " << seed;  // the reference makes a forest here
      }
    }
  }
}
