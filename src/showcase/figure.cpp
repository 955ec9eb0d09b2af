#include "voxrig/core/text.hpp"
#include "voxrig/showcase/figure.hpp"

#include <cmath>
#include <cstdio>

#include "voxrig/core/error.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

void FigureOptions::validate() const {
  if (values.empty() || values.size() > 8) throw InvalidArgument("a figure needs 1 to 8 --values");
  for (double v : values) {
    if (kind == FigureKind::thinness) SkeletonOptions{.thinness = v}.validate();
    else TreeOptions{.alpha = v}.validate();
  }
  skeleton.validate();
  tree.validate();
  if (panel < 64 || panel > 4096) throw InvalidArgument("panel size must be in 64..4096 pixels");
  rule.validate();
}

namespace {
std::string fmt(double v, int prec) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
}  // namespace

Image make_figure(const AnyGrid& volume, const FigureOptions& opt, Progress& progress) {
  opt.validate();
  const Mask mask = segment(volume, opt.rule);
  const ChamferField f = chamfer345_field(mask, {}, progress);
  if (f.d.empty()) throw InvalidData("the object is empty: nothing to draw");
  const VolumeRenderer renderer{AnyGrid(mask), RenderMode::shaded};
  const ResolvedSkeleton r = opt.skeleton.resolve(metric_of(f));
  std::vector<Image> panels;
  std::vector<std::string> captions;
  for (double v : opt.values) {
    progress.check();
    const double tp = opt.kind == FigureKind::thinness ? v : r.thinness;
    const double al = opt.kind == FigureKind::alpha ? v : opt.tree.alpha;
    const Skeleton s = extract_skeleton(f, {.thinness = tp}, progress);
    if (s.voxels.empty()) throw InvalidData("no skeletal voxel at thinness " + fmt(tp, 2));
    const SkeletonTree t = build_skeleton_tree(s, {.alpha = al}, progress);
    RenderOptions ro;
    ro.width = ro.height = opt.panel;
    ro.azimuth = opt.azimuth, ro.elevation = opt.elevation;
    ro.skeleton = &t;
    ro.overlay_edges = opt.kind == FigureKind::alpha;
    ro.overlay_joints = false;
    ro.node_scale = opt.kind == FigureKind::alpha ? 0.7 : 1.0;
    ro.surface_opacity = opt.kind == FigureKind::alpha ? 0.18 : 0.28;
    panels.push_back(renderer.render(ro, progress));
    if (opt.kind == FigureKind::thinness)
      captions.push_back("TP " + fmt(v, 2) + ": " + counted(s.voxels.size(), "voxel"));
    else
      captions.push_back("alpha " + fmt(v, 2) + ": weight " + fmt(t.total_weight, 1));
  }
  const std::string title = opt.kind == FigureKind::thinness
                                ? "Skeletal voxels for increasing thinness (alpha " + fmt(opt.tree.alpha, 2) + ")"
                                : "Skeleton trees for increasing alpha (TP " + fmt(r.thinness, 2) + ")";
  return make_sheet(panels, captions, title);
}

}  // namespace voxrig
