#pragma once
// Figure sheets like the paper's Fig. 1 (skeletons at several thinness values) and Fig. 2
// (skeleton trees for several alpha), drawn by the ray caster (render/render.hpp).
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/render/image.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

enum class FigureKind { thinness, alpha };

struct FigureOptions {
  FigureKind kind = FigureKind::thinness;
  std::vector<double> values;    // TP values (chamfer units) or alpha values ([0, 1])
  SkeletonOptions skeleton{.thinness = 2.0};  // for alpha sheets (the <3,4,5> chamfer DT)
  TreeOptions tree;                            // for thinness sheets
  int panel = 400;               // panel edge, pixels
  double azimuth = 35, elevation = 25;  // degrees
  SegmentRule rule;
  void validate() const;         // throws InvalidArgument
};

/// Labelled side-by-side panels of the object with its skeleton (thinness) or tree (alpha).
Image make_figure(const AnyGrid& volume, const FigureOptions& opt, Progress& progress = null_progress());

}  // namespace voxrig
