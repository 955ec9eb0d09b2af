#include "voxrig/pipeline/skeletonize.hpp"

#include <algorithm>
#include <tuple>
#include <utility>

#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/dt/euclidean.hpp"
#include "voxrig/dt/metric.hpp"
#include "voxrig/filter/filter.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig {
namespace {

std::string empty_object(std::string_view name) {
  return "'" + std::string(name) + "': the object is empty (no voxel passes the segmentation rule)";
}

}  // namespace

bool is_tree_file(std::string_view p) { return p.size() > 5 && p.ends_with(".json"); }

AnyGrid read_source(const VolumeSource& src, Timings* t) {
  return timed(t, "read", [&] { return read_volume(src.path, src.read); });
}

Mask object_of(const AnyGrid& volume, const VolumeSource& src, Timings* t) {
  Mask m = timed(t, "segment", [&] { return segment(volume, src.rule); });
  if (count_nonzero(m) == 0) throw InvalidData(empty_object(src.path));
  return m;
}

Mask mask_from_source(const VolumeSource& src, Timings* t) { return object_of(read_source(src, t), src, t); }

VolumeSource source_for(const SourceRequest& q, const SourceFieldNames& n) {
  VolumeSource src;
  src.path = q.path;
  ReadOptions& r = src.read;
  if (!q.spacing.empty() && q.spacing.size() != 3) throw InvalidArgument(n.spacing + " needs three numbers SX,SY,SZ");
  if (q.threshold && q.label) throw InvalidArgument("give " + n.threshold + " or " + n.label + ", not both");
  src.rule = q.threshold ? SegmentRule::threshold(*q.threshold)
             : q.label   ? SegmentRule::label(*q.label)
                         : SegmentRule::positive();
  // Any file given dims or a type is raw samples, whatever its extension.
  const bool is_raw = !q.dims.empty() || !q.type.empty() ||
                      (is_volume_path(q.path) && format_from_path(q.path) == VolumeFormat::raw);
  if (!is_raw) {
    if (!q.spacing.empty()) r.spacing = std::array<double, 3>{q.spacing[0], q.spacing[1], q.spacing[2]};
    if (q.big_endian || q.header_bytes)
      throw InvalidArgument(n.big_endian + " and " + n.header_bytes + " apply to raw input (with " + n.dims + " and " +
                            n.type + ")");
    r.series = q.series;
    return src;
  }
  if (q.dims.size() != 3) throw InvalidArgument("a raw input needs " + n.dims + " NX,NY,NZ");
  if (q.type.empty()) throw InvalidArgument("a raw input needs " + n.type + " (uint8, int16, float32, ...)");
  RawLayout L;
  for (std::size_t a = 0; a < 3; ++a) {
    if (q.dims[a] <= 0) throw InvalidArgument(n.dims + " must be positive");
    L.dims[a] = q.dims[a];
  }
  L.type = parse_voxel_type(q.type);
  if (!q.spacing.empty())
    for (std::size_t a = 0; a < 3; ++a) L.spacing[a] = q.spacing[a];
  L.big_endian = q.big_endian;
  L.header_bytes = q.header_bytes;
  r.raw = L;
  return src;
}

ObjectField field_from_mask(Mask m, const ResolvedSkeleton& so, Progress& progress, Timings* t, std::string_view name) {
  ObjectField f = timed(t, "distance", [&] { return distance_field(std::move(m), so, progress); });
  if (f.object_voxels == 0) throw InvalidData(empty_object(name));
  return f;
}

Skeleton skeleton_from_field(const ObjectField& f, const ResolvedSkeleton& so, Progress& progress, Timings* t) {
  Skeleton s = timed(t, "skeleton", [&] { return extract_skeleton(f, so, progress); });
  if (s.voxels.empty())
    throw InvalidData("no voxel passes thinness " + std::to_string(s.thinness) + ": lower the thinness");
  return s;
}

Skeleton skeleton_from_mask(const Mask& m, const SkeletonOptions& so, Progress& progress, Timings* t,
                            std::string_view name) {
  // The one check: a TP at or above the bound is refused before any work.
  const ResolvedSkeleton r = so.resolve(m.geometry());
  return skeleton_from_field(field_from_mask(m, r, progress, t, name), r, progress, t);
}

Skeleton skeleton_from_grid(const AnyGrid& v, const SegmentRule& rule, const SkeletonOptions& so, Progress& progress,
                            Timings* t, std::string_view name) {
  so.validate();  // before the segmentation; skeleton_from_mask() resolves on the grid
  const Mask m = timed(t, "segment", [&] { return segment(v, rule); });
  return skeleton_from_mask(m, so, progress, t, name);
}

Skeleton skeleton_from_source(const VolumeSource& src, const SkeletonOptions& so, Progress& progress, Timings* t) {
  so.validate();  // before the file is read
  const AnyGrid v = read_source(src, t);
  const Mask m = timed(t, "segment", [&] { return segment(v, src.rule); });
  return skeleton_from_mask(m, so, progress, t, src.path);
}

SkeletonTree tree_from_source(const VolumeSource& src, const SkeletonOptions& so, const TreeOptions& to,
                              Progress& progress, Timings* t) {
  if (is_tree_file(src.path)) return timed(t, "read", [&] { return read_tree(src.path); });
  to.validate();
  const Skeleton s = skeleton_from_source(src, so, progress, t);
  return timed(t, "tree", [&] { return build_skeleton_tree(s, to, progress); });
}

RestObject rest_object(const ObjectField& f) {
  RestObject o;
  o.mask = &f.mask;
  if (f.metric.kind == MetricKind::euclidean)
    o.radius = [&f](const Index3& v) { return euclidean_radius(f.euclidean.at2(v[0], v[1], v[2])); };
  else
    o.radius = [&f](const Index3& v) { return double(f.chamfer.at(v[0], v[1], v[2])); };
  return o;
}

SkeletonTree rig_from_source(const VolumeSource& src, const SkeletonOptions& so, const TreeOptions& to,
                             const RigOptions& ro, Progress& progress, Timings* t, RigStats* stats) {
  ro.validate();
  if (is_tree_file(src.path)) {
    const SkeletonTree tree = timed(t, "read", [&] { return read_tree(src.path); });
    return timed(t, "rig", [&] { return build_rig(tree, ro, nullptr, progress, stats); });
  }
  so.validate();
  to.validate();
  Mask m = mask_from_source(src, t);
  const ResolvedSkeleton r = so.resolve(m.geometry());
  return rig_from_mask(std::move(m), r, to, ro, progress, t, stats, src.path);
}

SurfaceNoise surface_noise(const Skeleton& s, const Mask& object) {
  SurfaceNoise out;
  if (s.voxels.empty()) return out;
  const auto& sp = s.grid.spacing;
  const double one = 1.01 * std::min({sp[0], sp[1], sp[2]}), u = s.metric.unit_mm(s.grid);
  std::size_t thin = 0;
  for (const auto& v : s.voxels) thin += v.dt * u <= one;
  const std::size_t faces = boundary_faces(object);
  out.one_voxel_share = double(thin) / double(s.voxels.size());
  out.one_voxel_per_100_faces = faces ? 100.0 * double(thin) / double(faces) : 0.0;
  out.noisy = s.voxels.size() >= 50 && (out.one_voxel_share >= 0.45 || out.one_voxel_per_100_faces >= 2.5);
  out.rough = s.voxels.size() >= 50 && out.one_voxel_per_100_faces >= 0.12;
  return out;
}

RigField rig_field(Mask mask, const ResolvedSkeleton& r, const TreeOptions& to, const RigOptions& ro, Progress& progress,
                   Timings* t, RigStats* stats, const std::string& source, const RigMaker& maker) {
  ro.validate();
  to.validate();
  using D = RigOptions::Denoise;
  if ((ro.fill_cavities > 0 || ro.denoise != D::off) && mask.values().borrowed()) {  // a caller's array (NumPy's) is never written
    Mask own = mask;  // a copy owns its values
    mask = std::move(own);
  }
  std::size_t filled = timed(t, "cavities", [&] { return fill_cavities(mask, std::size_t(ro.fill_cavities)); });
  progress.check();
  // The object's vote, its cavities filled; none where the vote takes more than a quarter of the
  // object (a part about a voxel thin, which no vote keeps: noisy bodies lose 4-10 %).
  auto vote = [&](const Mask& m) -> std::optional<Mask> {
    Mask v = timed(t, "denoise", [&] { return majority_filter(m); });
    progress.check();
    std::size_t kept = 0, before = 0;
    for (std::size_t i = 0; i < m.size(); ++i) before += m.values()[i] != 0, kept += m.values()[i] != 0 && v.values()[i] != 0;
    if (before == 0 || 4 * kept < 3 * before) return std::nullopt;
    fill_cavities(v, std::size_t(ro.fill_cavities));
    return v;
  };
  struct Made {
    RigField out;
    RigStats st;
    std::optional<InvalidData> failed;  // a forced template that did not fit
  };
  auto make = [&](ObjectField f, std::optional<Skeleton> s, bool own) {
    Made m{{std::move(f), SkeletonTree{}, own}, {}, std::nullopt};
    if (!s) s = skeleton_from_field(m.out.field, r, progress, t);
    try {
      if (maker) {
        m.out.rig = maker(m.out.field, std::move(*s), &m.st);  // sets m.st.skeletal_voxels
      } else {
        m.st.skeletal_voxels = s->voxels.size();
        const SkeletonTree tree = timed(t, "tree", [&] { return build_skeleton_tree(*s, to, progress); });
        const RestObject obj = rest_object(m.out.field);
        m.out.rig = timed(t, "rig", [&] { return build_rig(tree, ro, &obj, progress, &m.st); });
      }
    } catch (const InvalidData& e) {
      m.failed = e;
    }
    return m;
  };
  // The votes in a row while the skeleton says the surface is noisy (speckle of two voxels takes
  // two), at most kMaxVotes; `on` votes at least once. Empty where no vote could be taken; `now`
  // is the last vote's surface, measured on its skeleton `voted_skeleton`.
  constexpr int kMaxVotes = 3;
  int votes = 0;
  SurfaceNoise now;
  std::optional<Skeleton> voted_skeleton;
  auto voted = [&](const Mask& m, bool at_least_one) -> std::optional<ObjectField> {
    std::optional<ObjectField> out;
    while (votes < kMaxVotes && (now.noisy || (at_least_one && !out))) {
      std::optional<Mask> v = vote(out ? out->mask : m);
      if (!v) break;
      out = field_from_mask(std::move(*v), r, progress, t, source);
      ++votes;
      voted_skeleton = skeleton_from_field(*out, r, progress, t);
      now = surface_noise(*voted_skeleton, out->mask);
    }
    return out;
  };
  auto missed = [&](const Made& m) { return m.failed || (ro.templ != RigTemplate::none && m.st.templ == "none"); };
  // A vote's rig is better where a template fits it and none fits the object (or a forced one
  // fails on the object), or, with no template either way, where it has at most three quarters of
  // the joints. Otherwise the object is rigged as it is, its pieces and specks all kept (a
  // thresholded MRI's vote rigs no better, and would drop 121 of its 133 pieces).
  auto better = [](const Made& v, const Made& base) {
    if (v.failed) return false;
    if (base.failed) return true;
    if (v.st.templ != "none") return base.st.templ == "none";
    return base.st.templ == "none" && 4 * v.st.joints <= 3 * base.st.joints;
  };
  ObjectField f = field_from_mask(std::move(mask), r, progress, t, source);
  SurfaceNoise noise;
  std::optional<Skeleton> s;
  if (ro.denoise != D::off) {
    s = skeleton_from_field(f, r, progress, t);
    noise = now = surface_noise(*s, f.mask);
  }
  std::optional<Made> base, w;
  // The object's own rig, unless `on` has a vote to rig instead.
  std::optional<ObjectField> v;
  if (ro.denoise == D::on || (ro.denoise == D::automatic && noise.noisy)) v = voted(f.mask, ro.denoise == D::on);
  if (!v || ro.denoise != D::on) base = make(std::move(f), std::move(s), filled == 0);
  // A rough surface whose rig (the object's or the votes') fits no template gets one vote more:
  // it may let one fit (a lightly noisy scan; speckle a vote leaves rough).
  const bool rough_miss = ro.denoise == D::automatic && now.rough && votes < kMaxVotes;
  if (v) {
    w = make(std::move(*v), std::move(voted_skeleton), false);
    if (rough_miss && missed(*w) && (!base || missed(*base)))
      if (std::optional<Mask> m = vote(w->out.field.mask)) {
        Made x = make(field_from_mask(std::move(*m), r, progress, t, source), std::nullopt, false);
        if (!missed(x)) w = std::move(x), ++votes;
      }
  } else if (rough_miss && base && missed(*base)) {
    if (std::optional<Mask> m = vote(base->out.field.mask)) {
      Made x = make(field_from_mask(std::move(*m), r, progress, t, source), std::nullopt, false);
      if (!missed(x)) w = std::move(x), votes = 1;  // a rough surface's vote only for a template
    }
  }
  std::optional<Made> made;
  if (w && (!base || better(*w, *base))) made = std::move(w);
  else made = std::move(base), votes = 0;
  if (made->failed) throw *made->failed;
  made->st.cavities_filled = filled;
  made->st.denoised = votes > 0;
  made->st.votes = votes;
  made->st.one_voxel_share = noise.one_voxel_share;
  made->st.one_voxel_per_100_faces = noise.one_voxel_per_100_faces;
  if (stats) *stats = made->st;
  return std::move(made->out);
}

SkeletonTree rig_from_mask(Mask mask, const ResolvedSkeleton& r, const TreeOptions& to, const RigOptions& ro,
                           Progress& progress, Timings* t, RigStats* stats, const std::string& source) {
  return rig_field(std::move(mask), r, to, ro, progress, t, stats, source).rig;
}

namespace {
// Label limbs in poses read their label maps through the volume readers.
const bool label_reader_installed = [] {
  set_label_reader([](const std::filesystem::path& labels, double label) {
    return mask_from_source(VolumeSource{labels.string(), {}, SegmentRule::label(label)});
  });
  return true;
}();
}  // namespace

ResolvedSkeleton check_block_options(const Metric& m, const SkeletonOptions& opt) {
  const ResolvedSkeleton r = opt.resolve(m);
  if (opt.lossless && !(m.kind == MetricKind::chamfer && m.weights.is345()))
    throw InvalidArgument("lossless skeletons of chunked volumes need the <3,4,5> chamfer metric on an isotropic grid: on " +
                          m.name() + " the centres of maximal balls are not a local test");
  return r;
}

namespace {

ResolvedSkeleton check_block(const Index3& dims, const SkeletonOptions& opt, const Metric& m) {
  for (int a = 0; a < 3; ++a)
    if (dims[std::size_t(a)] < 3) throw InvalidArgument("a block with its halo must be at least 3 voxels on every axis");
  return check_block_options(m, opt);
}

}  // namespace

Skeleton skeleton_of_block(const Geometry& grid, const Index3& origin, const Index3& dims, const std::uint16_t* d,
                           const ChamferWeights& weights, const SkeletonOptions& opt) {
  Metric m;
  m.kind = MetricKind::chamfer;
  m.weights = weights;
  const ResolvedSkeleton r = check_block(dims, opt, m);
  ChamferField f;
  f.grid = grid;
  f.offset = {origin[0] - 1, origin[1] - 1, origin[2] - 1};
  f.dims = dims;
  f.weights = weights;
  f.d = VoxelVector<std::uint16_t>::borrow(const_cast<std::uint16_t*>(d), std::size_t(dims[0]) * dims[1] * dims[2], nullptr);
  return extract_skeleton(f, r);
}

Skeleton skeleton_of_block(const Geometry& grid, const Index3& origin, const Index3& dims, const double* d2,
                           const SkeletonOptions& opt) {
  const ResolvedSkeleton r = check_block(dims, opt, Metric::for_grid(MetricKind::euclidean, grid));
  EuclideanField f;
  f.grid = grid;
  f.offset = {origin[0] - 1, origin[1] - 1, origin[2] - 1};
  f.dims = dims;
  f.s2 = squared_spacing(grid.spacing);
  f.d2 = VoxelVector<double>::borrow(const_cast<double*>(d2), std::size_t(dims[0]) * dims[1] * dims[2], nullptr);
  return extract_skeleton(f, r);
}

Skeleton merge_block_skeletons(std::vector<Skeleton> parts, std::string_view name) {
  if (parts.empty()) throw InvalidArgument("no blocks to merge");
  Skeleton s = std::move(parts.front());
  std::size_t total = s.voxels.size();
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const Skeleton& p = parts[i];
    if (!(p.grid == s.grid) || !(p.metric == s.metric) || p.thinness != s.thinness || p.lossless != s.lossless)
      throw InvalidArgument("the blocks' skeletons disagree on the grid, the metric or the thinness");
    total += p.voxels.size();
  }
  s.voxels.reserve(total);
  for (std::size_t i = 1; i < parts.size(); ++i) {
    Skeleton& p = parts[i];
    s.object_voxels += p.object_voxels;
    s.thinness_voxels += p.thinness_voxels;
    s.cmb_voxels += p.cmb_voxels;
    s.voxels.insert(s.voxels.end(), p.voxels.begin(), p.voxels.end());
  }
  std::sort(s.voxels.begin(), s.voxels.end(), [](const SkeletalVoxel& a, const SkeletalVoxel& b) {
    return std::tie(a.voxel[2], a.voxel[1], a.voxel[0]) < std::tie(b.voxel[2], b.voxel[1], b.voxel[0]);
  });
  if (s.object_voxels == 0) throw InvalidData(empty_object(name));
  if (s.voxels.empty()) throw InvalidData("no voxel passes thinness " + std::to_string(s.thinness) + ": lower the thinness");
  return s;
}

}  // namespace voxrig
