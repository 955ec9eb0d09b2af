#include "voxrig/pipeline/skeletonize.hpp"

#include <utility>

#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {
namespace {

// Runs f as `stage` of `t` when the caller keeps timings.
template <class F>
auto timed(Timings* t, const std::string& stage, F&& f) {
  if (t) return t->time(stage, std::forward<F>(f));
  return f();
}

std::string empty_object(std::string_view name) {
  return "'" + std::string(name) + "': the object is empty (no voxel passes the segmentation rule)";
}

}  // namespace

bool is_tree_file(std::string_view p) { return p.size() > 5 && p.ends_with(".json"); }

AnyGrid read_source(const VolumeSource& src, Timings* t) {
  return timed(t, "read", [&] { return read_volume(src.path, src.read); });
}

Mask mask_from_source(const VolumeSource& src, Timings* t) {
  const AnyGrid v = read_source(src, t);
  Mask m = timed(t, "segment", [&] { return segment(v, src.rule); });
  if (count_nonzero(m) == 0) throw InvalidData(empty_object(src.path));
  return m;
}

Skeleton skeleton_from_mask(const Mask& m, const SkeletonOptions& so, Progress& progress, Timings* t,
                            std::string_view name) {
  so.validate();
  const Metric metric = Metric::for_grid(so.metric, m.geometry());
  so.resolve_thinness(metric);  // refuse a TP at or above the bound before any work
  Skeleton s;
  if (metric.kind == MetricKind::euclidean) {
    const EuclideanField f = timed(t, "distance", [&] { return euclidean_field(m, progress); });
    if (f.d2.empty()) throw InvalidData(empty_object(name));
    s = timed(t, "skeleton", [&] { return extract_skeleton(f, so, progress); });
  } else {
    const ChamferField f =
        timed(t, "distance", [&] { return chamfer_field(m, metric.weights, {.method = so.method}, progress); });
    if (f.d.empty()) throw InvalidData(empty_object(name));
    s = timed(t, "skeleton", [&] { return extract_skeleton(f, so, progress); });
  }
  if (s.voxels.empty())
    throw InvalidData("no voxel passes thinness " + std::to_string(s.thinness) + ": lower --thinness");
  return s;
}

Skeleton skeleton_from_grid(const AnyGrid& v, const SegmentRule& rule, const SkeletonOptions& so, Progress& progress,
                            Timings* t, std::string_view name) {
  so.validate();
  const Mask m = timed(t, "segment", [&] { return segment(v, rule); });
  return skeleton_from_mask(m, so, progress, t, name);
}

Skeleton skeleton_from_source(const VolumeSource& src, const SkeletonOptions& so, Progress& progress, Timings* t) {
  so.validate();
  const AnyGrid v = read_source(src, t);
  return skeleton_from_grid(v, src.rule, so, progress, t, src.path);
}

SkeletonTree tree_from_source(const VolumeSource& src, const SkeletonOptions& so, const TreeOptions& to,
                              Progress& progress, Timings* t) {
  if (is_tree_file(src.path)) return timed(t, "read", [&] { return read_tree(src.path); });
  to.validate();
  const Skeleton s = skeleton_from_source(src, so, progress, t);
  return timed(t, "tree", [&] { return build_skeleton_tree(s, to, progress); });
}

}  // namespace voxrig
