#pragma once
// Internals the rig's stages share (rig.cpp and template.cpp): the bridged node list and the
// breadth-first renumbering every rigged tree goes through.
#include <string>
#include <vector>

#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig::rig_detail {

// The rest tree with the bridges the rig adds.
struct Bridged {
  std::vector<TreeNode> nodes;  // old nodes first (same ids), then bridges; parents may be larger
  std::vector<char> cut;        // per node: its edge to the parent is a cut

  // Appends a chain of bridging nodes below `parent`; returns the last one (or `parent`).
  int append_chain(int parent, const std::vector<Ball>& chain);
};

// Breadth-first renumbering from the roots (in their order), children in raster order of their
// voxels, so that parents come first; `b.cut` follows the nodes. Throws InvalidData when the
// parent links do not reach every node from the roots. `new_ids`: old id -> new id.
void renumber(SkeletonTree& t, Bridged& b, std::vector<int>* new_ids = nullptr);

}  // namespace voxrig::rig_detail

namespace voxrig {
struct RigOptions;
struct RestObject;
}  // namespace voxrig

namespace voxrig::rig_detail {

// What fitting a template gave: a rig whose joints are the template's (the tree re-rooted at the
// pelvis, chains re-hung from their parent joints and joint nodes spliced in), or why not.
struct TemplateOutcome {
  bool fitted = false;
  std::string templ;  // humanoid or quadruped
  std::string why;    // when not fitted: one line naming what is missing
  double cost = 0;
  Vec3 up = Vec3::Zero(), front = Vec3::Zero(), left = Vec3::Zero();
  std::string frame_source = "fit";  // or "lps" (RigOptions::patient_frame)
  TreeRig rig;        // joints (names, kinds, parents) without limits
};

// Fits `opt.templ` (or both, automatic) to the renumbered bridged tree `t` (cut flags in
// `b.cut`); on success rewrites `t` and `b.cut` (nodes added, parents changed, renumbered).
TemplateOutcome fit_template(SkeletonTree& t, Bridged& b, const RestObject* obj, const RigOptions& opt,
                             Progress& progress);

}  // namespace voxrig::rig_detail
