#include <iostream>

#include "common.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_pose(CLI::App& app) {
  struct Opts {
    std::string tree, pose, out, volume, anim, map;
    int frame = -1;
    InputOptions values;  // the rest volume whose values the posed volume carries
    bool labels = false;
    PoseOptions po;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("pose", "apply a pose (rotations, radius edits, new limbs, IK) to a tree");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  auto* pose_opt = c->add_option("--pose", o->pose, "pose file (docs/pose-format.md)");
  auto* anim_opt = c->add_option("--anim", o->anim, "instead of --pose: a frame of this clip (.json, .bvh, .glb), retargeted by name");
  pose_opt->excludes(anim_opt);
  c->add_option("--frame", o->frame, "with --anim: the frame (0 = the first)")->needs(anim_opt);
  c->add_option("--map", o->map, "with --anim: retarget through this joint map (.json)")->needs(anim_opt);
  c->add_option("-o,--output", o->out, "posed tree file (.json)")->required();
  c->add_option("--tolerance", o->po.tolerance, "armature bend tolerance, mm")->capture_default_str();
  c->add_flag("--blend", o->po.blend, "blend bone transforms near joints (no cracks, no pile-up)");
  c->add_option("--volume", o->volume, "also write the posed volume (uint8 0/1, or the --values carried onto it)");
  c->add_option("--values", o->values.path, "with --volume: the rest volume whose grey values (inverse map) it carries")
      ->needs("--volume");
  c->add_flag("--labels", o->labels, "with --values LABELS: a label map, carried without blending (nearest rest voxel)")
      ->needs("--values");
  add_raw_options(c, o->values);
  add_switches(c, o->sw);
  c->callback([o] {
    if (!o->volume.empty()) {
      format_from_path(o->volume);  // a bad extension fails before the work
      check_not_input(o->volume);
    }
    if (o->pose.empty() && o->anim.empty()) throw InvalidArgument("pose needs --pose POSE.json or --anim CLIP --frame N");
    if (!o->anim.empty() && o->frame < 0) throw InvalidArgument("--anim needs --frame N (0 = the first frame)");
    Timings t;
    const SkeletonTree rest = t.time("read", [&] { return read_tree(o->tree); });
    SkeletonTree posed;
    ClipSource how;
    if (!o->anim.empty()) {
      std::optional<JointMap> map;
      if (!o->map.empty()) map = read_joint_map(o->map);
      const ImportedClip ic = t.time("read", [&] { return load_clip(o->anim, rest, o->po.tolerance, 0, map, &how); });
      posed = t.time("pose", [&] { return frame_tree(ic.rig, ic.clip, o->frame, o->po); });
    } else {
      const Pose p = t.time("read", [&] { return read_pose(o->pose); });
      posed = t.time("pose", [&] { return apply_pose(rest, p, o->po); });
    }
    std::size_t voxels = 0;
    if (!o->volume.empty()) {
      AnyGrid v;
      if (!o->values.path.empty()) {
        const AnyGrid rest_values = read_source(o->values.source(), &t);
        Mask object;
        v = t.time("values", [&] { return regrow_values(posed, rest_values, {.labels = o->labels}, null_progress(), &object); });
        voxels = count_nonzero(object);
      } else {
        Mask m = t.time("regrow", [&] { return reconstruct(posed); });
        voxels = count_nonzero(m);
        v = AnyGrid(std::move(m));
      }
      t.time("write", [&] { write_volume(o->volume, v); });
    }
    t.time("write", [&] { write_tree(o->out, posed); });
    if (o->sw.json)
      print_json({{"command", "pose"}, {"tree", o->tree}, {"pose", o->pose}, {"anim", o->anim}, {"frame", o->frame},
                  {"retarget", clip_source_json(how)}, {"output", o->out},
                  {"nodes", posed.nodes.size()}, {"added_nodes", posed.nodes.size() - rest.nodes.size()},
                  {"volume", o->volume}, {"rebuilt_voxels", voxels}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
