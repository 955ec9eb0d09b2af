#pragma once
// `voxrig demo`: the paper's pipeline end to end on the built-in insect, a fly-through of the
// built-in trachea, and the built-in figure walking through a template rig.
//
// Generates the insect, extracts the skeleton at TP 2.0, builds the tree (alpha 0.9), rotates
// the front-left leg 60 degrees about its hip joint (folding it under the body), regrows rest and
// posed volumes and writes everything into one folder:
//   insect.nrrd            the generated object (uint8 0/1)
//   insect_tree.json       the skeleton tree at rest
//   insect_rest.nrrd       regrowth of the rest tree
//   insect_posed.json      the tree with the leg rotated
//   insect_posed.nrrd/.vdb regrowth of the posed tree (.vdb: Blender's volume import)
//   insect.png, insect_tree.png, insect_posed.png   pictures (shaded; tree overlaid)
//   fig_thinness.png, fig_alpha.png                 the paper's Fig. 1 and Fig. 2 as sheets
//   fold/frame_0001.vdb .. frame_0024.vdb   the leg folding into the body (the paper's Fig. 6)
//   rig.bvh, rig.glb, fold_animation.json   the armature with that animation
//   leg_fold.mp4           the fold rendered (needs the ffmpeg program)
//   trachea_tree.json, trachea_centerlines.vtp, trachea_branches.csv   the built-in trachea's
//                          tree (TP 1.5) and its centreline network
//   trachea_path.json, trachea_camera.glb, trachea_fly.mp4, trachea_fly.png   virtual
//                          endoscopy: a flight from the top of the trachea into the left bronchus
//   figure.nrrd, figure_rig.json   the built-in figure and its humanoid template rig
//   walk.bvh               a Mixamo-named walk cycle (showcase/walk.hpp)
//   walk/frame_0001.vdb .. the walk retargeted onto the figure by name, figure_walk.png, and
//   figure_walk.mp4        its video (needs the ffmpeg program)
//   report.html            the self-contained report
//   summary.txt            sizes, quality, per-stage seconds (also returned as JSON)
#include <filesystem>

#include <nlohmann/json.hpp>

#include "voxrig/core/progress.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct DemoOptions {
  std::filesystem::path output_dir = "demo-out";
  SkeletonOptions skeleton{.thinness = 2.0};  // on the <3,4,5> chamfer DT
  TreeOptions tree;
  double leg_angle = 60.0;   // degrees
};

/// Runs the demo; returns the summary as JSON (the same facts as summary.txt).
nlohmann::json run_demo(const DemoOptions& opt = {}, Progress& progress = null_progress());

}  // namespace voxrig
