#pragma once
// The self-contained HTML report of a volume (`voxrig report`): its facts, its skeleton and tree,
// the regrowth quality of the plain and lossless skeletons, a thinness sweep and the stage timings.
// A showcase of the method built from the pipeline's steps, not a step of it.
#include <string>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct ReportOptions {
  SkeletonOptions skeleton{.thinness = 2.0};  // on the <3,4,5> chamfer DT
  TreeOptions tree;
  SegmentRule rule;
  std::string title = "voxrig report";
  int image = 420;        // picture edge, pixels
};

/// One self-contained HTML page (pictures embedded as PNG data URIs): the volume's facts, the
/// skeleton and tree for the parameters, the regrowth quality of the TP and lossless skeletons,
/// a thinness sweep (skeletal voxels, missing voxels and Dice against TP from 0 to the bound, for
/// the plain and lossless skeletons: inline SVG charts and their numbers) and the stage timings.
std::string make_report(const AnyGrid& volume, const std::string& name, const ReportOptions& opt,
                        Progress& progress = null_progress());

}  // namespace voxrig
