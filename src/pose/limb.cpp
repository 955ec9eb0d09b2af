#include "voxrig/pose/limb.hpp"

#include <algorithm>
#include <limits>
#include <string>

#include "voxrig/core/error.hpp"

namespace voxrig {

namespace {
void check_node(const SkeletonTree& t, int n, const char* what) {
  if (n < 0 || n >= int(t.nodes.size()))
    throw InvalidArgument(std::string(what) + " " + std::to_string(n) + " is not a node of the tree");
}
}  // namespace

std::vector<int> limb_nodes(const SkeletonTree& t, int joint, int child) {
  check_node(t, joint, "joint");
  check_node(t, child, "child");
  const auto adj = t.adjacency();
  const auto& nb = adj[std::size_t(joint)];
  if (std::find(nb.begin(), nb.end(), child) == nb.end())
    throw InvalidArgument("node " + std::to_string(child) + " is not adjacent to joint " +
                          std::to_string(joint));
  std::vector<char> seen(t.nodes.size(), 0);
  seen[std::size_t(joint)] = 1;
  seen[std::size_t(child)] = 1;
  std::vector<int> out{child};
  for (std::size_t h = 0; h < out.size(); ++h)
    for (int v : adj[std::size_t(out[h])])
      if (!seen[std::size_t(v)]) {
        seen[std::size_t(v)] = 1;
        out.push_back(v);
      }
  return out;
}

void rotate_limb(SkeletonTree& t, int joint, int child, const Eigen::Matrix3d& R) {
  const auto limb = limb_nodes(t, joint, child);
  const Geometry& g = t.grid;
  const Vec3 J = t.nodes[std::size_t(joint)].position;
  const Vec3 Jw = g.index_to_world(J);
  for (int n : limb) {
    Vec3& p = t.nodes[std::size_t(n)].position;
    p = g.world_to_index(Jw + R * (g.index_to_world(p) - Jw));
  }
}

int nearest_node(const SkeletonTree& t, const Vec3& p) {
  int best = -1;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < t.nodes.size(); ++i) {
    const double d = (t.nodes[i].position - p).squaredNorm();
    if (d < bd) bd = d, best = int(i);
  }
  return best;
}

LimbChoice find_limb(const SkeletonTree& t, const Vec3& hinge, const Vec3& tip) {
  if (t.nodes.size() < 2) throw InvalidData("a tree of one node has no limbs");
  const int foot = nearest_node(t, tip);
  std::vector<int> path{foot};  // foot -> root
  while (t.nodes[std::size_t(path.back())].parent >= 0)
    path.push_back(t.nodes[std::size_t(path.back())].parent);
  if (path.size() < 2) throw InvalidData("the limb's tip is a root: no joint above it");
  // The joint: the path node (not the tip) nearest the hinge point.
  std::size_t best = 1;
  double bd = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < path.size(); ++i) {
    const double d = (t.nodes[std::size_t(path[i])].position - hinge).squaredNorm();
    if (d < bd) bd = d, best = i;
  }
  return {path[best], path[best - 1]};
}

}  // namespace voxrig
