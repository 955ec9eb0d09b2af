#include "voxrig/path/network.hpp"

#include <algorithm>
#include <deque>

#include "voxrig/core/error.hpp"

namespace voxrig {

Network centerline_network(const SkeletonTree& t, const PathOptions& opt, bool prune) {
  opt.validate();
  Network net;
  if (t.nodes.empty()) return net;
  const auto keep = prune ? pruned_tree_nodes(t) : std::vector<char>(t.nodes.size(), 1);
  const auto adj_all = t.adjacency();
  const std::size_t n = t.nodes.size();
  std::vector<std::vector<int>> adj(n);
  for (std::size_t u = 0; u < n; ++u)
    if (keep[u])
      for (int v : adj_all[u])
        if (keep[std::size_t(v)]) adj[u].push_back(v);
  std::vector<int> vertex_of(n, -1);
  for (std::size_t u = 0; u < n; ++u)
    if (keep[u] && adj[u].size() != 2) {
      vertex_of[u] = int(net.vertices.size());
      net.vertices.push_back({int(u), int(adj[u].size()), adj[u].size() <= 1 ? "end" : "junction"});
    }
  // A component that is a closed loop cannot occur in a tree; a component of degree-2 nodes
  // only cannot either (its two ends have degree 1).
  const BallSet balls(t);
  std::vector<char> seen_vertex(net.vertices.size(), 0);
  // Components: flood the kept nodes from each tree root's component.
  std::vector<int> comp(n, -1);
  int ncomp = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!keep[s] || comp[s] >= 0) continue;
    std::vector<int> stack{int(s)};
    comp[s] = ncomp;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int v : adj[std::size_t(u)])
        if (comp[std::size_t(v)] < 0) comp[std::size_t(v)] = ncomp, stack.push_back(v);
    }
    ++ncomp;
  }
  std::vector<int> root_vertex(std::size_t(ncomp), -1);
  for (std::size_t vi = 0; vi < net.vertices.size(); ++vi) {
    const NetworkVertex& v = net.vertices[vi];
    if (v.kind != "end") continue;
    int& r = root_vertex[std::size_t(comp[std::size_t(v.node)])];
    if (r < 0) { r = int(vi); continue; }
    const TreeNode &a = t.nodes[std::size_t(v.node)], &b = t.nodes[std::size_t(net.vertices[std::size_t(r)].node)];
    if (a.dt > b.dt || (a.dt == b.dt && v.node < net.vertices[std::size_t(r)].node)) r = int(vi);
  }
  struct Todo {
    int vertex, parent_branch;
    double abscissa;
    std::optional<Vec3> up;
  };
  for (int c = 0; c < ncomp; ++c) {
    const int rv = root_vertex[std::size_t(c)];
    if (rv < 0) continue;  // a single kept node has degree 0: an "end" too, so never here
    net.roots.push_back(rv);
    std::deque<Todo> todo{{rv, -1, 0.0, std::nullopt}};
    seen_vertex[std::size_t(rv)] = 1;
    while (!todo.empty()) {
      const Todo cur = todo.front();
      todo.pop_front();
      const int start = net.vertices[std::size_t(cur.vertex)].node;
      for (int first : adj[std::size_t(start)]) {
        // Walk the chain of degree-2 nodes to the next vertex.
        std::vector<int> chain{start};
        int prev = start, u = first;
        while (vertex_of[std::size_t(u)] < 0) {
          chain.push_back(u);
          const auto& a = adj[std::size_t(u)];
          const int next = a[0] == prev ? a[1] : a[0];
          prev = u, u = next;
        }
        chain.push_back(u);
        const int end_vertex = vertex_of[std::size_t(u)];
        if (seen_vertex[std::size_t(end_vertex)]) continue;  // the way we came
        seen_vertex[std::size_t(end_vertex)] = 1;
        NetworkBranch b;
        b.id = int(net.branches.size());
        b.parent = cur.parent_branch;
        b.from = cur.vertex, b.to = end_vertex;
        b.abscissa0 = cur.abscissa;
        b.line = centerline(t, balls, chain, opt, cur.up);
        const Vec3 last_up = b.line.samples.back().up;
        const double next_abscissa = cur.abscissa + b.line.length_mm;
        net.branches.push_back(std::move(b));
        todo.push_back({end_vertex, int(net.branches.size()) - 1, next_abscissa, last_up});
      }
    }
  }
  return net;
}

}  // namespace voxrig
