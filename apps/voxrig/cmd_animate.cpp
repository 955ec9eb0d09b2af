#include <iostream>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

struct AnimateArgs {
  InputOptions in;
  std::string anim, dir, video, size = "512x512", metric = "chamfer", values, mode, fit = "object", slice, slice_mm,
      axis = "z";
  std::vector<double> window;
  int montage = 0;
  InputOptions rest;
  std::vector<double> view;
  SkeletonOptions so;
  TreeOptions to;
  AnimateOptions ao;
  double tolerance = 2.0, fps = 0;
  std::string map;
  OutputSwitches sw;
};

// The video's options from the flags (size, camera, mode, window, slices); true when it draws
// slices.
bool animate_video_options(AnimateArgs& o) {
  o.ao.video = o.video;
  const auto [w, h] = parse_size(o.size);
  o.ao.render.width = w, o.ao.render.height = h;
  o.ao.render.fit = o.fit == "grid" ? Fit::grid : Fit::object;  // either way one camera for every frame
  if (!o.view.empty()) o.ao.render.azimuth = o.view[0], o.ao.render.elevation = o.view[1];
  const std::string mode = !o.mode.empty() ? o.mode : !o.values.empty() ? "dvr" : "shaded";
  o.ao.render.mode = mode == "mip" ? RenderMode::mip : mode == "dvr" ? RenderMode::dvr : RenderMode::shaded;
  if (!o.window.empty()) {
    if (!(o.window[1] > o.window[0])) throw InvalidArgument("--window LO,HI needs HI > LO");
    o.ao.render.window = std::array<double, 2>{o.window[0], o.window[1]};
  }
  if (int(!o.slice.empty()) + int(!o.slice_mm.empty()) + int(o.montage > 0) > 1)
    throw InvalidArgument("--slice, --slice-mm and --montage exclude each other");
  const bool slices = !o.slice.empty() || !o.slice_mm.empty() || o.montage > 0;
  if (slices && o.video.empty()) throw InvalidArgument("--slice, --slice-mm and --montage draw the --render video");
  if (!o.video.empty() && !o.mode.empty() && slices) throw InvalidArgument("--mode is for ray-cast videos, not slices");
  if (!o.video.empty()) {
    const std::string& v = o.video;
    if (!v.ends_with(".mp4") && !v.ends_with(".gif"))
      throw InvalidArgument("--render writes an .mp4 or .gif video");
  }
  return slices;
}

// The rest tree (and, with --values, the grey rest volume it samples): from a tree file, or
// skeletonised from the volume.
SkeletonTree animate_rest(AnimateArgs& o, AnyGrid& grey, Progress& progress, Timings& t) {
  SkeletonTree rest;
  if (o.ao.labels && o.values != "inverse")
    throw InvalidArgument("--labels goes with --values inverse (the forward map averages labels)");
  if (!o.values.empty()) {
    o.ao.values = o.values == "forward" ? ValueMapping::forward : ValueMapping::inverse;
    if (is_tree_file(o.in.path)) {
      if (o.rest.path.empty())
        throw InvalidArgument("--values with a TREE.json input needs --rest REST_VOLUME (the grey volume)");
      rest = t.time("read", [&] { return read_tree(o.in.path); });
      grey = t.time("read_values", [&] { return read_source(o.rest.source()); });
    } else {
      grey = read_source(o.in.source(), &t);
      const Skeleton s = skeleton_from_grid(grey, o.in.rule(), o.so, progress, &t, o.in.path);
      rest = t.time("tree", [&] { return build_skeleton_tree(s, o.to, progress); });
    }
    o.ao.rest = &grey;
  } else {
    if (!o.rest.path.empty()) throw InvalidArgument("--rest goes with --values");
    rest = tree_from_source(o.in.source(), o.so, o.to, progress, &t);
  }
  return rest;
}

// The slice (or montage) each video frame draws, windowed from the background up.
void animate_slices(AnimateArgs& o, const Geometry& grid) {
  const auto [w, h] = parse_size(o.size);
  SliceOptions so;
  so.width = w, so.height = h;
  if (o.ao.render.window) so.window = o.ao.render.window;
  else if (o.ao.rest) {
    const auto r = value_range(*o.ao.rest);
    so.window = std::array<double, 2>{std::max(r[0], o.ao.background), r[1]};  // the background shows black
  }
  if (so.window && !((*so.window)[1] > (*so.window)[0])) so.window.reset();
  if (o.montage > 0) so.axis = o.axis[0] - 'x';
  else parse_slice(o.slice.empty() ? o.slice_mm : o.slice, !o.slice_mm.empty(), grid, so);
  o.ao.slice = so;
  o.ao.montage = o.montage;
}

void run_animate(AnimateArgs& o) {
  o.so.metric = parse_metric_kind(o.metric);
  const bool slices = animate_video_options(o);
  o.ao.validate();
  TerminalProgress progress(o.sw.quiet);
  Timings t;
  AnyGrid grey;
  const SkeletonTree rest = animate_rest(o, grey, progress, t);
  if (slices) animate_slices(o, rest.grid);
  std::optional<JointMap> map;
  if (!o.map.empty()) map = read_joint_map(o.map);
  ClipSource how;
  const ImportedClip ic = t.time("load_animation", [&] { return load_clip(o.anim, rest, o.tolerance, o.fps, map, &how); });
  const AnimateResult r = animate_to_files(ic.rig, ic.clip, o.dir, o.ao, progress);
  for (const auto& [k, v] : r.timings.items()) t.add(k, v);
  progress.finish();
  if (o.sw.json) {
    print_json({{"command", "animate"}, {"input", o.in.path}, {"animation", o.anim}, {"output", o.dir},
                {"format", o.ao.format}, {"frames", r.frames}, {"fps", ic.clip.fps},
                {"joints", ic.rig.armature.joints.size()}, {"retarget", clip_source_json(how)}, {"timings", t.to_json()}});
  } else if (!o.sw.quiet) {
    std::cerr << counted(std::uint64_t(r.frames), "frame") << " -> " << o.dir << "/frame_0001." << (o.ao.format == "nii" ? "nii.gz" : o.ao.format)
              << " ...\n";
  }
}

}  // namespace

void register_animate(CLI::App& app) {
  auto o = std::make_shared<AnimateArgs>();
  auto* c = app.add_subcommand("animate", "regrow one volume per frame of an animation (JSON, BVH or glTF)");
  c->add_option("input", o->in.path, "volume (skeletonised first) or TREE.json")->required();
  c->add_option("--anim", o->anim, "ANIM.json, rig.bvh or rig.glb/.gltf; a BVH of another skeleton is retargeted by name")
      ->required();
  c->add_option("--map", o->map, "retarget through this joint map (.json: {clip joint: rig joint})");
  c->add_option("-o,--output", o->dir, "output folder: frame_0001.vdb, ...")->required();
  c->add_option("--format", o->ao.format, "vdb (Blender volume sequence) | nrrd | nii")
      ->check(CLI::IsMember({"vdb", "nrrd", "nii"}))
      ->capture_default_str();
  c->add_flag("--blend", o->ao.pose.blend, "blended joints: no cracks outside bends, no pile-up inside");
  c->add_option("--render", o->video, "also render the frames to a video (.mp4 or .gif)");
  c->add_option("--size", o->size, "video frame size WIDTHxHEIGHT");
  c->add_option("--view", o->view, "video camera AZIMUTH,ELEVATION (degrees)")->delimiter(',')->expected(2);
  c->add_option("--mode", o->mode, "video: shaded | mip | dvr, as render draws them (default dvr with --values, else shaded)")
      ->check(CLI::IsMember({"shaded", "mip", "dvr"}));
  c->add_option("--window", o->window, "video, mip/dvr and slices: LO,HI values (default: the rest volume's range)")
      ->delimiter(',')->expected(2);
  c->add_option("--fit", o->fit, "video camera: frame every frame's object (default, one fixed camera) or the grid")
      ->check(CLI::IsMember({"object", "grid"}));
  c->add_option("--slice", o->slice, "video: AXIS=INDEX, one grey slice of each frame with the object's outline");
  c->add_option("--slice-mm", o->slice_mm, "video: AXIS=MM, the slice nearest that world coordinate");
  c->add_option("--montage", o->montage, "video: N evenly spaced slices of each frame along --axis");
  c->add_option("--axis", o->axis, "the montage's axis (default z)")->check(CLI::IsMember({"x", "y", "z"}));
  c->add_option("--fps", o->fps, "glTF sampling rate (default: the file's key spacing)");
  c->add_option("--tolerance", o->tolerance, "armature bend tolerance, mm")->capture_default_str();
  c->add_option("--thinness", o->so.thinness, "volume input: TP in the DT's unit (default: the metric's)");
  add_metric_option(c, o->metric);
  c->add_option("--alpha", o->to.alpha, "volume input: connectivity")->capture_default_str();
  c->add_flag("--lossless", o->so.lossless, "volume input: lossless skeleton");
  c->add_option("--values", o->values,
                "frames keep the input's grey values (its voxel type): inverse (sample the rest volume "
                "through each node's inverse map) | forward (the paper's: carry rest voxels, average)")
      ->check(CLI::IsMember({"forward", "inverse"}));
  c->add_option("--rest", o->rest.path, "with --values and a TREE.json input: the rest-pose grey volume");
  c->add_option("--background", o->ao.background, "with --values: the value outside the object")->capture_default_str();
  c->add_flag("--labels", o->ao.labels,
              "with --values inverse: the input is a label map, carried without blending (each voxel the label of its "
              "nearest rest voxel)");
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] { run_animate(*o); });
}

}  // namespace voxrig::cli
