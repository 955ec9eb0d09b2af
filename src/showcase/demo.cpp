#include "voxrig/showcase/demo.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <system_error>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/interchange/bvh.hpp"
#include "voxrig/interchange/gltf.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/path/path_io.hpp"
#include "voxrig/render/flythrough.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/showcase/figure.hpp"
#include "voxrig/showcase/report.hpp"
#include "voxrig/showcase/walk.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/pose/limb.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/render/video.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace fs = std::filesystem;

namespace voxrig {

namespace {
nlohmann::json quality_json(const Quality& q) {
  return {{"object", q.object}, {"rebuilt", q.rebuilt}, {"missing", q.missing},
          {"extra", q.extra}, {"dice", q.dice}};
}

// What the demo's stages hand each other.
struct Demo {
  const DemoOptions& opt;
  Progress& progress;
  fs::path dir;
  Timings t;
  Insect insect;
  Skeleton skeleton;
  SkeletonTree rest, posed;
  Mask rest_mask, posed_mask;
  Quality q_rest;
  LimbChoice limb;
  std::vector<int> limb_ids;
  int fold_frames = 0;
  std::string bone_name, video_note = "leg_fold.mp4";
  // The trachea fly-through.
  SkeletonTree trachea;
  Centerline flight;
  std::size_t branches = 0;
  std::string fly_note = "trachea_fly.mp4";
  // The figure's walk.
  std::string walk_template, walk_map, walk_note = "figure_walk.mp4";
  std::size_t walk_joints = 0, walk_mapped = 0;
  int walk_frames = 0;
};

// The insect, its DT, skeleton and tree, and the rest regrowth.
void build_rest(Demo& d) {
  d.insect = d.t.time("generate", [] { return generate_insect(); });
  const Mask& mask = d.insect.mask;
  const SkeletonOptions& so = d.opt.skeleton;
  const ChamferField f = d.t.time("distance", [&] { return chamfer345_field(mask, {}, d.progress); });
  d.skeleton = d.t.time("skeleton", [&] { return extract_skeleton(f, so, d.progress); });
  d.rest = d.t.time("tree", [&] { return build_skeleton_tree(d.skeleton, d.opt.tree, d.progress); });
  d.rest_mask = d.t.time("regrow_rest", [&] { return reconstruct(d.rest, {}, d.progress); });
  d.q_rest = compare(mask, d.rest_mask);
}

// Folds the front-left leg under the body: a rotation about the body axis (+x) at the hip.
void pose_leg(Demo& d) {
  const InsectLeg& leg = d.insect.legs.front();
  d.posed = d.rest;
  d.limb = find_limb(d.rest, leg.hip, leg.foot);
  d.limb_ids = limb_nodes(d.rest, d.limb.joint, d.limb.child);
  d.t.time("pose", [&] {
    const double a = -d.opt.leg_angle * std::numbers::pi / 180.0;  // left leg (+y) swings down and in
    rotate_limb(d.posed, d.limb.joint, d.limb.child, Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix());
  });
  d.posed_mask = d.t.time("regrow_posed", [&] { return reconstruct(d.posed, {}, d.progress); });
}

void write_volumes(Demo& d) {
  d.t.time("write", [&] {
    write_volume(d.dir / "insect.nrrd", AnyGrid(d.insect.mask));
    write_tree(d.dir / "insect_tree.json", d.rest);
    write_volume(d.dir / "insect_rest.nrrd", AnyGrid(d.rest_mask));
    write_tree(d.dir / "insect_posed.json", d.posed);
    write_volume(d.dir / "insect_posed.nrrd", AnyGrid(d.posed_mask));
    write_volume(d.dir / "insect_posed.vdb", AnyGrid(d.posed_mask));
  });
}

// The object, its skeleton tree, the posed regrowth, and the paper's Fig. 1 and 2 sheets.
void write_pictures(Demo& d) {
  d.t.time("pictures", [&] {
    const AnyGrid mask(d.insect.mask);
    RenderOptions ro;
    const VolumeRenderer vr{mask, RenderMode::shaded};
    write_png(d.dir / "insect.png", vr.render(ro, d.progress));
    RenderOptions rt = ro;
    rt.skeleton = &d.rest;
    write_png(d.dir / "insect_tree.png", vr.render(rt, d.progress));
    const VolumeRenderer vp{AnyGrid(d.posed_mask), RenderMode::shaded};
    write_png(d.dir / "insect_posed.png", vp.render(ro, d.progress));
    FigureOptions fo{.kind = FigureKind::thinness, .values = {2.0, 2.6, 2.85}, .panel = 320};
    write_png(d.dir / "fig_thinness.png", make_figure(mask, fo, d.progress));
    fo.kind = FigureKind::alpha;
    fo.values = {0.5, 0.75, 0.95};
    write_png(d.dir / "fig_alpha.png", make_figure(mask, fo, d.progress));
  });
}

// The paper's Fig. 6: the leg folds into the body over 24 frames, as a VDB sequence for Blender,
// the rig as BVH and glTF, the animation file and a video of the frames.
void write_fold_animation(Demo& d) {
  d.t.time("animation", [&] {
    Animation anim;
    anim.fps = 24;
    anim.interpolation = Interpolation::smooth;
    Keyframe k0, k1;
    k0.time = 0;
    k1.time = 23.0 / 24.0;
    LimbRotation lr;
    lr.joint = {d.limb.joint, "demo"};
    lr.child = NodeRef{d.limb.child, "demo"};
    lr.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-d.opt.leg_angle * std::numbers::pi / 180.0, Vec3::UnitX()));
    k1.pose.rotations.push_back(lr);
    anim.keys = {k0, k1};
    const Rig rig = make_rig(d.rest, anim);
    const Clip clip = bake(anim, rig);
    const int hinge = rig.armature.joint_of_node(d.limb.joint);
    for (const Joint& jt : rig.armature.joints)
      if (jt.parent == hinge && jt.edge_child == d.limb.child) d.bone_name = jt.name;
    AnimateOptions ao;
    ao.render.width = ao.render.height = 384;
    ao.render.azimuth = 60, ao.render.elevation = 20;
    ao.render.fit = Fit::grid;  // a fixed camera
    if (find_ffmpeg().empty())
      d.video_note = "not written: " + std::string(kFfmpegMissing);
    else
      ao.video = d.dir / "leg_fold.mp4";
    d.fold_frames = animate_to_files(rig, clip, d.dir / "fold", ao, d.progress).frames;
    write_bvh(d.dir / "rig.bvh", rig, clip);
    write_gltf(d.dir / "rig.glb", rig, clip);
    nlohmann::json a = {{"format", "voxrig-animation"}, {"version", 1}, {"fps", 24}, {"interpolation", "smooth"}};
    a["keyframes"] = {{{"time", 0}, {"pose", {{"rotations", nlohmann::json::array()}}}},
                      {{"time", 23.0 / 24.0},
                       {"pose", {{"rotations", {{{"joint", d.limb.joint}, {"child", d.limb.child}, {"axis", {1, 0, 0}},
                                                 {"angle", -d.opt.leg_angle}}}}}}}};
    write_text_file(d.dir / "fold_animation.json", a.dump(1) + "\n");
  });
}

// The built-in figure rigged with the humanoid template, and a walk cycle written as a
// Mixamo-named BVH retargeted onto it by name: a VDB sequence, a video and one picture.
void write_walk(Demo& d) {
  d.t.time("walk", [&] {
    const Mask mask = generate_figure().mask;
    const ResolvedSkeleton rs = d.opt.skeleton.resolve(mask.geometry());
    RigStats st;
    const SkeletonTree rig = rig_from_mask(mask, rs, d.opt.tree, RigOptions{.templ = RigTemplate::humanoid}, d.progress, nullptr, &st);
    d.walk_template = st.templ;
    d.walk_joints = st.joints;
    write_volume(d.dir / "figure.nrrd", AnyGrid(mask));
    write_tree(d.dir / "figure_rig.json", rig);
    write_walk_bvh(d.dir / "walk.bvh", {.frames = 24, .fps = 24});
    ClipSource how;
    const ImportedClip ic = load_clip(d.dir / "walk.bvh", rig, 2.0, 0, std::nullopt, &how);
    d.walk_map = how.map;
    d.walk_mapped = how.mapped.size();
    AnimateOptions ao;
    ao.pose.blend = true;
    ao.render.width = 320, ao.render.height = 384;
    ao.render.azimuth = 70, ao.render.elevation = 10;
    ao.render.fit = Fit::grid;
    if (find_ffmpeg().empty()) d.walk_note = "not written: " + std::string(kFfmpegMissing);
    else ao.video = d.dir / "figure_walk.mp4";
    d.walk_frames = animate_to_files(ic.rig, ic.clip, d.dir / "walk", ao, d.progress).frames;
    const SkeletonTree mid = frame_tree(ic.rig, ic.clip, d.walk_frames / 4, ao.pose);
    const VolumeRenderer vr{AnyGrid(reconstruct(mid)), RenderMode::shaded};
    RenderOptions ro;
    ro.width = 320, ro.height = 384, ro.azimuth = 70, ro.elevation = 10;
    write_png(d.dir / "figure_walk.png", vr.render(ro, d.progress));
  });
}

// Virtual endoscopy: the built-in trachea's tree (TP 1.5: at 2.0 the main tube, whose axis falls
// between voxel centres, has no skeletal voxels), its centreline network, and a flight from the
// top of the trachea down into the left bronchus.
void write_fly_through(Demo& d) {
  d.t.time("trachea_tree", [&] {
    const Mask tr = generate_trachea();
    d.trachea = build_skeleton_tree(skeleton_from_mask(tr, {.thinness = 1.5}, d.progress), d.opt.tree, d.progress);
  });
  d.t.time("centerlines", [&] {
    const BallSet balls(d.trachea);
    const int top = node_at(d.trachea, balls, Vec3(255.5, 255.5, 170));
    const int bronchus = node_at(d.trachea, balls, Vec3(420, 240, 12));
    PathOptions po;
    po.step = 1.5;
    d.flight = path_between(d.trachea, top, bronchus, po);
    const Network net = centerline_network(d.trachea);
    d.branches = net.branches.size();
    write_tree(d.dir / "trachea_tree.json", d.trachea);
    write_path(d.dir / "trachea_path.json", d.flight, po.step);
    write_network_vtp(d.dir / "trachea_centerlines.vtp", net);
    write_branches_csv(d.dir / "trachea_branches.csv", net);
  });
  d.t.time("fly_through", [&] {
    FlyThroughOptions fo;
    fo.width = 320, fo.height = 240;
    write_camera_gltf(d.dir / "trachea_camera.glb", d.flight, fo.fov, double(fo.width) / fo.height, fo.fps);
    const EndoscopyRenderer r(d.trachea, d.flight, fo, d.progress);
    write_png(d.dir / "trachea_fly.png", r.frame(d.flight.samples.size() / 2));
    if (find_ffmpeg().empty()) {
      d.fly_note = "not written: " + std::string(kFfmpegMissing);
      return;
    }
    const int frames = int(d.flight.samples.size());
    encode_video(d.dir / "trachea_fly.mp4", frames, fo.fps, [&](int i) {
      d.progress.check();
      d.progress.update("fly-through", double(i) / frames);
      return r.frame(std::size_t(i));
    }, d.progress);
  });
}

void write_report(Demo& d) {
  d.t.time("report", [&] {
    write_text_file(d.dir / "report.html",
                    make_report(AnyGrid(d.insect.mask), "insect (voxrig generate insect)",
                                {.skeleton = d.opt.skeleton, .tree = d.opt.tree, .title = "voxrig demo: the synthetic insect"},
                                d.progress));
  });
}

nlohmann::json summary_json(const Demo& d) {
  const InsectLeg& leg = d.insect.legs.front();
  nlohmann::json j;
  j["command"] = "demo";
  j["output_dir"] = d.dir.string();
  j["grid"] = {{"dims", d.insect.mask.geometry().dims}};
  j["object_voxels"] = d.skeleton.object_voxels;
  j["skeletal_voxels"] = d.skeleton.voxels.size();
  j["thinness"] = d.skeleton.thinness;
  j["alpha"] = d.opt.tree.alpha;
  j["tree"] = {{"nodes", d.rest.nodes.size()}, {"components", d.rest.components()},
               {"root", d.rest.root}, {"total_weight", d.rest.total_weight}};
  j["limb"] = {{"name", leg.name}, {"joint", d.limb.joint}, {"child", d.limb.child},
               {"nodes", d.limb_ids.size()}, {"angle_degrees", d.opt.leg_angle}, {"axis", {1, 0, 0}}};
  j["rest_quality"] = quality_json(d.q_rest);
  j["posed_voxels"] = count_nonzero(d.posed_mask);
  j["animation"] = {{"frames", d.fold_frames}, {"folder", "fold"}, {"bvh", "rig.bvh"}, {"gltf", "rig.glb"},
                    {"bone", d.bone_name}};
  j["fly_through"] = {{"tree_nodes", d.trachea.nodes.size()}, {"branches", d.branches},
                      {"samples", d.flight.samples.size()}, {"length_mm", d.flight.length_mm},
                      {"video", d.fly_note}, {"path", "trachea_path.json"}, {"camera", "trachea_camera.glb"}};
  j["walk"] = {{"template", d.walk_template}, {"joints", d.walk_joints}, {"clip", "walk.bvh"}, {"map", d.walk_map},
               {"mapped_joints", d.walk_mapped}, {"frames", d.walk_frames}, {"folder", "walk"}, {"video", d.walk_note}};
  j["timings"] = d.t.to_json();
  return j;
}

// summary.txt: what was made, then the measured seconds (the only lines that differ run to run).
std::string summary_text(const Demo& d) {
  const Mask& mask = d.insect.mask;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(4);
  o << "voxrig demo: the synthetic insect\n"
    << "  grid              " << mask.nx() << " x " << mask.ny() << " x " << mask.nz() << "\n"
    << "  object voxels     " << d.skeleton.object_voxels << "\n"
    << "  skeletal voxels   " << d.skeleton.voxels.size() << " (thinness " << d.skeleton.thinness << ")\n"
    << "  skeleton tree     " << d.rest.nodes.size() << " nodes, " << d.rest.components()
    << " component(s), alpha " << d.opt.tree.alpha << ", weight " << d.rest.total_weight << "\n"
    << "  rest regrowth     rebuilt " << d.q_rest.rebuilt << ", missing " << d.q_rest.missing
    << ", extra " << d.q_rest.extra << ", dice " << d.q_rest.dice << "\n"
    << "  posed             " << d.insect.legs.front().name << " rotated " << d.opt.leg_angle << " deg about x at node "
    << d.limb.joint << " (" << d.limb_ids.size() << " limb nodes), " << count_nonzero(d.posed_mask) << " voxels\n"
    << "  pictures          insect.png, insect_tree.png, insect_posed.png, fig_thinness.png, fig_alpha.png\n"
    << "  animation         " << d.fold_frames << " frames: fold/frame_0001.vdb ..., rig.bvh, rig.glb, fold_animation.json\n"
    << "  video             " << d.video_note << "\n"
    << "  fly-through       trachea, " << d.trachea.nodes.size() << " tree nodes, " << d.branches << " branches; "
    << d.flight.samples.size() << " samples over " << d.flight.length_mm << " mm from the top into the left bronchus: "
    << d.fly_note << ", trachea_fly.png, trachea_path.json, trachea_camera.glb, trachea_centerlines.vtp, trachea_branches.csv\n"
    << "  walk              the figure rigged with the " << d.walk_template << " template (" << d.walk_joints
    << " joints), walk.bvh (Mixamo names) retargeted through the " << d.walk_map << " map (" << d.walk_mapped
    << " joints): " << d.walk_frames << " frames walk/frame_0001.vdb ..., figure_walk.png, " << d.walk_note << "\n"
    << "  report            report.html\n"
    << "  seconds\n";
  for (const auto& [name, v] : d.t.items()) o << "    " << name << std::string(16 - std::min<std::size_t>(15, name.size()), ' ') << v << "\n";
  o << "    total           " << d.t.total() << "\n";
  return o.str();
}
}  // namespace

nlohmann::json run_demo(const DemoOptions& opt, Progress& progress) {
  std::error_code ec;
  fs::create_directories(opt.output_dir, ec);
  if (ec || !fs::is_directory(opt.output_dir))
    throw IoError("cannot create output folder '" + opt.output_dir.string() + "'");
  Demo d{.opt = opt, .progress = progress, .dir = opt.output_dir};
  build_rest(d);
  pose_leg(d);
  write_volumes(d);
  write_pictures(d);
  write_fold_animation(d);
  write_fly_through(d);
  write_walk(d);
  write_report(d);
  nlohmann::json j = summary_json(d);
  const std::string text = summary_text(d);
  write_text_file(d.dir / "summary.txt", text);
  j["summary"] = text;
  return j;
}

}  // namespace voxrig
