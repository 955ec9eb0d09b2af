#pragma once
// The centreline network: every branch of the pruned skeleton tree between branch points and
// ends, each a centreline (centerline.hpp), and the junction-and-end graph they form.
//
// What it computes: the armature's spur pruning, then the graph whose vertices are the kept
// nodes of degree != 2 (ends and junctions) and whose edges are the chains of degree-2 nodes
// between them. Each chain becomes a branch, oriented away from the network's root: the end of
// largest radius of each component (ties: the smaller id), the inlet of an airway or a vessel
// tree in practice. A branch's parent is the branch that arrives at its first junction; its
// `up` frame starts from the parent's last frame, so normals run on across junctions.
// Abscissae run from the network root (VMTK's convention), not from each branch's start.
//
// Complexity: O(n) for the graph, plus one centreline per branch.
#include <string>
#include <vector>

#include "voxrig/path/centerline.hpp"

namespace voxrig {

struct NetworkVertex {
  int node = -1;               // tree node id
  int degree = 0;              // in the pruned tree
  std::string kind;            // "end" or "junction"
};

struct NetworkBranch {
  int id = 0;
  int parent = -1;             // parent branch id, -1 at a network root
  int from = -1, to = -1;      // vertex indices
  double abscissa0 = 0;        // arc length from the network root to the branch's start, mm
  Centerline line;             // line.nodes: the tree nodes from `from` to `to`
};

struct Network {
  std::vector<NetworkVertex> vertices;
  std::vector<NetworkBranch> branches;  // parents before children
  std::vector<int> roots;               // vertex index of each component's root
};

/// The network of a tree, branches sampled every opt.step mm. With `prune` false every node is
/// kept: the tree is a centreline already (a centreline tree, an SWC file), and the spur pruning
/// (whose covered-leaf pass costs a scan of the tree per leaf it removes) is skipped.
Network centerline_network(const SkeletonTree& tree, const PathOptions& opt = {}, bool prune = true);

}  // namespace voxrig
