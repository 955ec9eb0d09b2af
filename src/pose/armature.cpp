#include "voxrig/pose/armature.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

#include "voxrig/core/error.hpp"
#include "voxrig/core/polyline.hpp"

namespace voxrig {

void ArmatureOptions::validate() const {
  if (!(tolerance > 0) || !std::isfinite(tolerance))
    throw InvalidArgument("armature tolerance must be a positive length (mm)");
  if (!(prune >= 0) || !std::isfinite(prune)) throw InvalidArgument("the prune factor must be >= 0");
}

std::string_view to_string(JointKind k) {
  switch (k) {
    case JointKind::root: return "root";
    case JointKind::branch: return "branch";
    case JointKind::end: return "end";
    case JointKind::bend: return "bend";
    case JointKind::forced: return "joint";
  }
  return "?";
}

Vec3 rest_world(const SkeletonTree& t, int node) {
  return t.grid.index_to_world(t.nodes[std::size_t(node)].position);
}

int Armature::find(const std::string& name) const {
  if (!name.empty() && std::all_of(name.begin(), name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    int id = -1;
    const auto [end, ec] = std::from_chars(name.data(), name.data() + name.size(), id);
    return ec == std::errc() && end == name.data() + name.size() ? joint_of_node(id) : -1;
  }
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return int(i);
  return -1;
}

int Armature::joint_of_node(int node) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].node == node) return int(i);
  return -1;
}

std::vector<std::vector<int>> Armature::child_joints() const {
  std::vector<std::vector<int>> c(joints.size());
  for (std::size_t i = 1; i < joints.size(); ++i) c[std::size_t(joints[i].parent)].push_back(int(i));
  return c;
}

namespace {

// The state build_armature's stages share: which nodes are key (joints) and which are pruned.
struct KeyNodes {
  const SkeletonTree& t;
  std::vector<std::vector<int>> children, adj;
  std::vector<char> key, pruned;
  int n;

  explicit KeyNodes(const SkeletonTree& tree)
      : t(tree), children(tree.children()), adj(tree.adjacency()), key(tree.nodes.size(), 0),
        pruned(tree.nodes.size(), 0), n(int(tree.nodes.size())), degree(tree.nodes.size()) {
    for (std::size_t i = 0; i < degree.size(); ++i) degree[i] = int(adj[i].size());
  }
  /// Neighbours not pruned: O(1) (kept up to date by prune()).
  int eff_degree(int i) const { return degree[std::size_t(i)]; }
  void prune(int v) {
    if (pruned[std::size_t(v)]) return;
    pruned[std::size_t(v)] = 1;
    for (int w : adj[std::size_t(v)]) --degree[std::size_t(w)];
  }

 private:
  std::vector<int> degree;
};

// Roots, and the nodes the caller names, are joints whatever the shape.
void force_joints(KeyNodes& k, const ArmatureOptions& opt) {
  auto check = [&](int e) {
    if (e < 0 || e >= k.n) throw InvalidArgument("joint node " + std::to_string(e) + " is not a node of the tree");
  };
  for (int e : opt.extra_joints) check(e), k.key[std::size_t(e)] = 1;
  for (int e : opt.joint_nodes) check(e), k.key[std::size_t(e)] = 1;
  for (int i = 0; i < k.n; ++i)
    if (k.t.nodes[std::size_t(i)].parent < 0) k.key[std::size_t(i)] = 1;
}

// Prunes spurs: a leaf chain shorter than the radius of the ball where it starts (x prune) is
// surface noise of the skeleton, not a limb. Each branch node loses its spurs shortest first
// while it still branches (three or more neighbours), so the longer of two short branches
// survives as the continuation. When a node stops branching its chains run on through it: the
// next round measures them again. Each round is linear in the tree (the degrees are counters),
// and a round removes every spur it can: a hub of 50,000 spurs once took 50,000 rounds.
void prune_spurs(KeyNodes& k, double prune) {
  const SkeletonTree& t = k.t;
  const int n = k.n;
  const double mm_per_unit = t.metric.unit_mm(t.grid);  // a radius unit in mm (1 for the Euclidean DT)
  struct Spur {
    double len;
    int leaf, base;
    std::vector<int> chain;
  };
  for (bool changed = true; changed;) {
    changed = false;
    std::vector<Spur> spurs;
    for (int e = 0; e < n; ++e) {
      if (k.pruned[std::size_t(e)] || k.key[std::size_t(e)] || k.eff_degree(e) != 1) continue;
      std::vector<int> chain{e};
      int prev = e, u = e;
      double len = 0;
      while (true) {
        int next = -1;
        for (int v : k.adj[std::size_t(u)])
          if (!k.pruned[std::size_t(v)] && v != prev) {
            next = v;  // u is a leaf or a chain node: there is one way on
            break;
          }
        if (next < 0) break;
        len += (rest_world(t, next) - rest_world(t, u)).norm();
        prev = u, u = next;
        if (k.eff_degree(u) != 2 || k.key[std::size_t(u)]) break;
        chain.push_back(u);
      }
      if (k.eff_degree(u) < 3) continue;  // the chain ends at a root or a forced joint: a limb
      if (len < prune * t.nodes[std::size_t(u)].dt * mm_per_unit) spurs.push_back({len, e, u, std::move(chain)});
    }
    // Per branch node, shortest first (ties: the smaller leaf id), while it still branches.
    std::sort(spurs.begin(), spurs.end(), [](const Spur& a, const Spur& b) {
      return a.base != b.base ? a.base < b.base : a.len != b.len ? a.len < b.len : a.leaf < b.leaf;
    });
    for (const Spur& sp : spurs) {
      if (k.eff_degree(sp.base) < 3) continue;
      for (int v : sp.chain) k.prune(v);
      changed = true;
    }
  }
}

// Branch points and ends of what is left are joints.
void mark_branches_and_ends(KeyNodes& k) {
  for (int i = 0; i < k.n; ++i) {
    if (k.pruned[std::size_t(i)]) continue;
    const int d = k.eff_degree(i);
    if (d >= 3 || d <= 1) k.key[std::size_t(i)] = 1;
  }
}

// Bends: Douglas-Peucker on every chain between key nodes.
void mark_bends(KeyNodes& k, double tolerance) {
  for (int s = 0; s < k.n; ++s) {
    if (!k.key[std::size_t(s)]) continue;
    for (int c : k.children[std::size_t(s)]) {
      if (k.pruned[std::size_t(c)]) continue;
      std::vector<int> chain{s};
      int u = c;
      while (true) {
        chain.push_back(u);
        if (k.key[std::size_t(u)]) break;
        int next = -1;
        for (int v : k.children[std::size_t(u)])
          if (!k.pruned[std::size_t(v)]) next = v;
        if (next < 0) break;
        u = next;
      }
      std::vector<Vec3> pts;
      for (int v : chain) pts.push_back(rest_world(k.t, v));
      const std::vector<char> keep = douglas_peucker(pts, tolerance);
      for (std::size_t i = 1; i + 1 < chain.size(); ++i)
        if (keep[i]) k.key[std::size_t(chain[i])] = 1;
    }
  }
}

}  // namespace

namespace {
Armature build_armature_nodes(const SkeletonTree& t, const ArmatureOptions& opt);
}  // namespace

Armature build_armature(const SkeletonTree& t, const ArmatureOptions& opt) {
  opt.validate();
  if (t.nodes.empty()) throw InvalidData("the tree has no nodes");
  if (t.rig && !opt.exact) {
    // The rig's joints, then its names, kinds and limits over the same binding.
    ArmatureOptions ro;
    ro.exact = true;
    ro.extra_joints = opt.extra_joints;
    for (const RigJoint& rj : t.rig->joints) ro.joint_nodes.push_back(rj.node);
    Armature a = build_armature_nodes(t, ro);
    std::vector<int> rig_of(t.nodes.size(), -1);
    for (std::size_t r = 0; r < t.rig->joints.size(); ++r) rig_of[std::size_t(t.rig->joints[r].node)] = int(r);
    for (Joint& j : a.joints)
      if (const int r = rig_of[std::size_t(j.node)]; r >= 0) {
        const RigJoint& rj = t.rig->joints[std::size_t(r)];
        j.name = rj.name;
        j.kind = rj.kind == "root" ? JointKind::root : rj.kind == "branch" ? JointKind::branch
               : rj.kind == "end" ? JointKind::end : JointKind::bend;
        j.limits = rj.limits;
      }
    return a;
  }
  return build_armature_nodes(t, opt);
}

namespace {
Armature build_armature_nodes(const SkeletonTree& t, const ArmatureOptions& opt) {
  const int n = int(t.nodes.size());
  KeyNodes k(t);
  force_joints(k, opt);
  if (!opt.exact) {
    prune_spurs(k, opt.prune);
    mark_branches_and_ends(k);
    mark_bends(k, opt.tolerance);
  }
  const auto& children = k.children;
  const auto& adj = k.adj;
  const auto& key = k.key;
  // First key descendants of every node (bottom-up: children have larger ids).
  std::vector<int> first_key(static_cast<std::size_t>(n), -1), count(static_cast<std::size_t>(n), 0);
  for (int i = n - 1; i >= 0; --i) {
    for (int c : children[std::size_t(i)]) {
      if (key[std::size_t(c)]) {
        ++count[std::size_t(i)];
        first_key[std::size_t(i)] = c;
      } else {
        count[std::size_t(i)] += count[std::size_t(c)];
        if (count[std::size_t(c)] > 0) first_key[std::size_t(i)] = first_key[std::size_t(c)];
      }
    }
  }
  // Joints in node order (breadth-first); names from the key tree's shape.
  Armature a;
  std::vector<int> joint_index(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    if (!key[std::size_t(i)]) continue;
    Joint j;
    j.node = i;
    j.degree = int(adj[std::size_t(i)].size());
    const int p = t.nodes[std::size_t(i)].parent;
    if (p < 0) {
      j.kind = JointKind::root;
      j.name = a.joints.empty() ? "root" : "root_" + std::to_string(i);
    } else {
      int u = i, prev = i;
      while (!key[std::size_t(u)] || u == i) {
        prev = u;
        u = t.nodes[std::size_t(u)].parent;
      }
      j.parent = joint_index[std::size_t(u)];
      j.edge_child = prev;
      j.kind = count[std::size_t(i)] == 0 ? JointKind::end : count[std::size_t(i)] >= 2 ? JointKind::branch : JointKind::bend;
      j.name = std::string(to_string(j.kind)) + "_" + std::to_string(i);
    }
    joint_index[std::size_t(i)] = int(a.joints.size());
    a.joints.push_back(j);
  }
  // Binding: key nodes to their own bone; a node on a chain to the bone of the one key node
  // below it; a spur (no key node below) rides with the node it hangs from, so a side branch
  // off a forearm turns with the forearm; unjointed forks move with the bone of their nearest
  // key ancestor. Parents come first (smaller ids), so one pass suffices.
  a.node_bone.assign(static_cast<std::size_t>(n), 0);
  std::vector<int> key_above(static_cast<std::size_t>(n), -1);  // nearest key ancestor's joint
  for (int i = 0; i < n; ++i) {
    const int p = t.nodes[std::size_t(i)].parent;
    if (p >= 0) key_above[std::size_t(i)] = key[std::size_t(p)] ? joint_index[std::size_t(p)] : key_above[std::size_t(p)];
    if (key[std::size_t(i)]) {
      a.node_bone[std::size_t(i)] = joint_index[std::size_t(i)];
    } else if (count[std::size_t(i)] == 1) {
      a.node_bone[std::size_t(i)] = joint_index[std::size_t(first_key[std::size_t(i)])];
    } else if (count[std::size_t(i)] == 0 && p >= 0 && !key[std::size_t(p)] && count[std::size_t(p)] <= 1) {
      a.node_bone[std::size_t(i)] = a.node_bone[std::size_t(p)];  // a spur off a chain, or on a spur
    } else {
      a.node_bone[std::size_t(i)] = key_above[std::size_t(i)];
    }
  }
  return a;
}
}  // namespace

BoneTransforms forward_kinematics(const SkeletonTree& rest, const Armature& arm,
                                  const std::vector<Eigen::Quaterniond>& local, const Vec3& root_t) {
  BoneTransforms T(arm.joints.size(), Eigen::Isometry3d::Identity());
  for (std::size_t j = 0; j < arm.joints.size(); ++j) {
    const Joint& jt = arm.joints[j];
    const Eigen::Quaterniond q = j < local.size() ? local[j].normalized() : Eigen::Quaterniond::Identity();
    Eigen::Isometry3d parent = Eigen::Isometry3d::Identity();
    Vec3 pivot;
    if (jt.parent < 0) {
      pivot = rest_world(rest, jt.node);
      if (j == 0) parent.translate(root_t);
    } else {
      parent = T[std::size_t(jt.parent)];
      pivot = rest_world(rest, arm.joints[std::size_t(jt.parent)].node);
    }
    Eigen::Isometry3d r = Eigen::Isometry3d::Identity();
    r.translate(pivot);
    r.rotate(q);
    r.translate(-pivot);
    T[j] = parent * r;
  }
  return T;
}

void local_from_transforms(const SkeletonTree& rest, const Armature& arm, const BoneTransforms& T,
                           std::vector<Eigen::Quaterniond>& local, Vec3& root_t) {
  local.assign(arm.joints.size(), Eigen::Quaterniond::Identity());
  root_t = Vec3::Zero();
  for (std::size_t j = 0; j < arm.joints.size(); ++j) {
    const Joint& jt = arm.joints[j];
    const Eigen::Isometry3d rel = jt.parent < 0 ? T[j] : T[std::size_t(jt.parent)].inverse() * T[j];
    local[j] = Eigen::Quaterniond(rel.rotation()).normalized();
    if (j == 0) {
      const Vec3 r = rest_world(rest, jt.node);
      root_t = T[0] * r - r;
    }
  }
}

nlohmann::json joints_json(const SkeletonTree& t, const Armature& a) {
  nlohmann::json js = nlohmann::json::array();
  for (const Joint& j : a.joints) {
    const TreeNode& n = t.nodes[std::size_t(j.node)];
    const Vec3 w = t.grid.index_to_world(n.position);
    js.push_back({{"name", j.name},
                  {"kind", to_string(j.kind)},
                  {"node", j.node},
                  {"position", {n.position.x(), n.position.y(), n.position.z()}},
                  {"world", {w.x(), w.y(), w.z()}},
                  {"radius", n.dt},
                  {"radius_mm", n.dt * t.metric.unit_mm(t.grid)},
                  {"degree", j.degree},
                  {"parent", j.parent < 0 ? nlohmann::json(nullptr) : nlohmann::json(a.joints[std::size_t(j.parent)].name)},
                  {"limits", {{"cone", j.limits.cone}, {"twist", {j.limits.twist_min, j.limits.twist_max}}}}});
  }
  return js;
}

}  // namespace voxrig

