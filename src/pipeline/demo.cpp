#include "voxrig/pipeline/demo.hpp"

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
#include "voxrig/interchange/interchange.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/pipeline/figure.hpp"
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
}  // namespace

nlohmann::json run_demo(const DemoOptions& opt, Progress& progress) {
  std::error_code ec;
  fs::create_directories(opt.output_dir, ec);
  if (ec || !fs::is_directory(opt.output_dir))
    throw IoError("cannot create output folder '" + opt.output_dir.string() + "'");
  const fs::path dir = opt.output_dir;
  Timings t;
  const Insect insect = t.time("generate", [] { return generate_insect(); });
  const Mask& mask = insect.mask;
  const SkeletonOptions so{.thinness = opt.thinness};
  const ChamferField f = t.time("distance", [&] { return chamfer345_field(mask, {}, progress); });
  const Skeleton s = t.time("skeleton", [&] { return extract_skeleton(f, so, progress); });
  const SkeletonTree rest = t.time("tree", [&] {
    return build_skeleton_tree(s, {.alpha = opt.alpha}, progress);
  });
  const Mask rest_mask = t.time("regrow_rest", [&] { return reconstruct(rest, {}, progress); });
  const Quality q_rest = compare(mask, rest_mask);

  // Fold the front-left leg under the body: rotate about the body axis (+x) at the hip joint.
  const InsectLeg& leg = insect.legs.front();
  SkeletonTree posed = rest;
  const LimbChoice limb = find_limb(rest, leg.hip, leg.foot);
  const auto limb_ids = limb_nodes(rest, limb.joint, limb.child);
  t.time("pose", [&] {
    const double a = -opt.leg_angle * std::numbers::pi / 180.0;  // left leg (+y) swings down and in
    rotate_limb(posed, limb.joint, limb.child, Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix());
  });
  const Mask posed_mask = t.time("regrow_posed", [&] { return reconstruct(posed, {}, progress); });

  t.time("write", [&] {
    write_volume(dir / "insect.nrrd", AnyGrid(mask));
    write_tree(dir / "insect_tree.json", rest);
    write_volume(dir / "insect_rest.nrrd", AnyGrid(rest_mask));
    write_tree(dir / "insect_posed.json", posed);
    write_volume(dir / "insect_posed.nrrd", AnyGrid(posed_mask));
    write_volume(dir / "insect_posed.vdb", AnyGrid(posed_mask));
  });

  // Pictures: the object, its skeleton tree, the posed regrowth, the paper's Fig. 1 and 2
  // sheets, the leg folding (video) and the report.
  std::string video_note = "leg_fold.mp4";
  t.time("pictures", [&] {
    RenderOptions ro;
    const VolumeRenderer vr{AnyGrid(mask), RenderMode::shaded};
    write_png(dir / "insect.png", vr.render(ro, progress));
    RenderOptions rt = ro;
    rt.skeleton = &rest;
    write_png(dir / "insect_tree.png", vr.render(rt, progress));
    const VolumeRenderer vp{AnyGrid(posed_mask), RenderMode::shaded};
    write_png(dir / "insect_posed.png", vp.render(ro, progress));
    FigureOptions fo{.kind = FigureKind::thinness, .values = {2.0, 2.6, 2.85}, .panel = 320};
    write_png(dir / "fig_thinness.png", make_figure(AnyGrid(mask), fo, progress));
    fo.kind = FigureKind::alpha;
    fo.values = {0.5, 0.75, 0.95};
    write_png(dir / "fig_alpha.png", make_figure(AnyGrid(mask), fo, progress));
  });
  // The paper's Fig. 6: the leg folds into the body over 24 frames, as a VDB sequence for
  // Blender, the rig as BVH and glTF, and a video of the frames.
  int fold_frames = 0;
  std::string bone_name;
  t.time("animation", [&] {
    Animation anim;
    anim.fps = 24;
    anim.interpolation = Interpolation::smooth;
    Keyframe k0, k1;
    k0.time = 0;
    k1.time = 23.0 / 24.0;
    LimbRotation lr;
    lr.joint = {limb.joint, "demo"};
    lr.child = NodeRef{limb.child, "demo"};
    lr.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(-opt.leg_angle * std::numbers::pi / 180.0, Vec3::UnitX()));
    k1.pose.rotations.push_back(lr);
    anim.keys = {k0, k1};
    const Rig rig = make_rig(rest, anim);
    const Clip clip = bake(anim, rig);
    const int hinge = rig.armature.joint_of_node(limb.joint);
    for (const Joint& jt : rig.armature.joints)
      if (jt.parent == hinge && jt.edge_child == limb.child) bone_name = jt.name;
    AnimateOptions ao;
    ao.render.width = ao.render.height = 384;
    ao.render.azimuth = 60, ao.render.elevation = 20;
    ao.render.fit = Fit::grid;  // a fixed camera
    if (find_ffmpeg().empty())
      video_note = "not written: ffmpeg is missing (apt-get install ffmpeg)";
    else
      ao.video = dir / "leg_fold.mp4";
    fold_frames = animate_to_files(rig, clip, dir / "fold", ao, progress).frames;
    write_bvh(dir / "rig.bvh", rig, clip);
    write_gltf(dir / "rig.glb", rig, clip);
    write_text_file(dir / "fold_animation.json", [&] {
      nlohmann::json a = {{"format", "voxrig-animation"}, {"version", 1}, {"fps", 24}, {"interpolation", "smooth"}};
      a["keyframes"] = {{{"time", 0}, {"pose", {{"rotations", nlohmann::json::array()}}}},
                        {{"time", 23.0 / 24.0},
                         {"pose", {{"rotations", {{{"joint", limb.joint}, {"child", limb.child}, {"axis", {1, 0, 0}},
                                                   {"angle", -opt.leg_angle}}}}}}}};
      return a.dump(1) + "\n";
    }());
  });
  t.time("report", [&] {
    write_text_file(dir / "report.html",
                    make_report(AnyGrid(mask), "insect (voxrig generate insect)",
                                {.thinness = opt.thinness, .alpha = opt.alpha, .title = "voxrig demo: the synthetic insect"},
                                progress));
  });

  nlohmann::json j;
  j["command"] = "demo";
  j["output_dir"] = dir.string();
  j["grid"] = {{"dims", mask.geometry().dims}};
  j["object_voxels"] = s.object_voxels;
  j["skeletal_voxels"] = s.voxels.size();
  j["thinness"] = opt.thinness;
  j["alpha"] = opt.alpha;
  j["tree"] = {{"nodes", rest.nodes.size()}, {"components", rest.components()},
               {"root", rest.root}, {"total_weight", rest.total_weight}};
  j["limb"] = {{"name", leg.name}, {"joint", limb.joint}, {"child", limb.child},
               {"nodes", limb_ids.size()}, {"angle_degrees", opt.leg_angle}, {"axis", {1, 0, 0}}};
  j["rest_quality"] = quality_json(q_rest);
  j["posed_voxels"] = count_nonzero(posed_mask);
  j["animation"] = {{"frames", fold_frames}, {"folder", "fold"}, {"bvh", "rig.bvh"}, {"gltf", "rig.glb"},
                    {"bone", bone_name}};
  j["timings"] = t.to_json();

  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(4);
  o << "voxrig demo: the synthetic insect\n"
    << "  grid              " << mask.nx() << " x " << mask.ny() << " x " << mask.nz() << "\n"
    << "  object voxels     " << s.object_voxels << "\n"
    << "  skeletal voxels   " << s.voxels.size() << " (thinness " << opt.thinness << ")\n"
    << "  skeleton tree     " << rest.nodes.size() << " nodes, " << rest.components()
    << " component(s), alpha " << opt.alpha << ", weight " << rest.total_weight << "\n"
    << "  rest regrowth     rebuilt " << q_rest.rebuilt << ", missing " << q_rest.missing
    << ", extra " << q_rest.extra << ", dice " << q_rest.dice << "\n"
    << "  posed             " << leg.name << " rotated " << opt.leg_angle << " deg about x at node "
    << limb.joint << " (" << limb_ids.size() << " limb nodes), " << count_nonzero(posed_mask)
    << " voxels\n"
    << "  pictures          insect.png, insect_tree.png, insect_posed.png, fig_thinness.png, fig_alpha.png\n"
    << "  animation         " << fold_frames << " frames: fold/frame_0001.vdb ..., rig.bvh, rig.glb, fold_animation.json\n"
    << "  video             " << video_note << "\n"
    << "  report            report.html\n"
    << "  seconds\n";
  for (const auto& [name, v] : t.items()) o << "    " << name << std::string(16 - std::min<std::size_t>(15, name.size()), ' ') << v << "\n";
  o << "    total           " << t.total() << "\n";
  write_text_file(dir / "summary.txt", o.str());
  j["summary"] = o.str();
  return j;
}

}  // namespace voxrig
