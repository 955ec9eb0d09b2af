#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_export(CLI::App& app) {
  struct Opts {
    std::string tree, anim, out;
    double tolerance = 2.0;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("export", "export the armature (and its animation) as BVH or glTF 2.0 binary");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("--anim", o->anim, "ANIM.json (or a .bvh/.glb to convert); default: the rest pose");
  c->add_option("-o,--output", o->out, "rig.bvh | rig.glb | rig.gltf")->required();
  c->add_option("--tolerance", o->tolerance, "armature bend tolerance, mm")->capture_default_str();
  add_switches(c, o->sw);
  c->callback([o] {
    const std::string& out = o->out;
    if (!out.ends_with(".bvh") && !out.ends_with(".glb") && !out.ends_with(".gltf")) throw InvalidArgument("'" + out + "': export writes .bvh, .glb or .gltf");
    Timings t;
    const SkeletonTree rest = t.time("read", [&] { return read_tree(o->tree); });
    ImportedClip ic;
    if (o->anim.empty()) {
      ic.rig = make_rig(rest, Animation{}, o->tolerance);
      ic.clip = rest_clip(ic.rig);
    } else {
      ic = t.time("load_animation", [&] { return load_clip(o->anim, rest, o->tolerance); });
    }
    t.time("write", [&] {
      if (out.ends_with(".bvh")) write_bvh(out, ic.rig, ic.clip);
      else write_gltf(out, ic.rig, ic.clip);
    });
    if (o->sw.json)
      print_json({{"command", "export"}, {"output", out}, {"joints", ic.rig.armature.joints.size()},
                  {"frames", ic.clip.frames()}, {"fps", ic.clip.fps}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
