#include "elbow_study.hpp"

#include <cmath>

#include "voxrig/filter/filter.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"

namespace voxrig {

namespace {
ShapeFigures figures(const Mask& m) { return {count_nonzero(m), boundary_faces(m), roughness(m)}; }
}  // namespace

ElbowStudy elbow_study(double angle, double thinness, bool lossless) {
  Geometry g;
  g.dims = {96, 64, 64};
  Mask m(g);
  const Vec3 a(16, 32, 32), b(80, 32, 32);
  for (int k = 0; k < 64; ++k)
    for (int j = 0; j < 64; ++j)
      for (int i = 0; i < 96; ++i) {
        const Vec3 p(i, j, k);
        const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
        m(i, j, k) = (p - (a + t * (b - a))).norm() <= 9.0;
      }
  const SkeletonTree rest = build_skeleton_tree(skeleton_from_mask(m, {.thinness = thinness, .lossless = lossless}));
  const LimbChoice c = find_limb(rest, Vec3(48, 32, 32), b);
  Pose pose;
  LimbRotation r;
  r.joint = {c.joint, "elbow"};
  r.child = NodeRef{c.child, "elbow"};
  r.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(angle * M_PI / 180.0, Vec3::UnitZ()));
  pose.rotations.push_back(r);
  ElbowStudy s;
  s.nodes = int(rest.nodes.size());
  s.rest = figures(reconstruct(rest));
  s.rigid = figures(reconstruct(apply_pose(rest, pose, {.blend = false})));
  s.blended = figures(reconstruct(apply_pose(rest, pose, {.blend = true}), {.fill_stretched_edges = true}));
  return s;
}

}  // namespace voxrig
