#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_export(CLI::App& app) {
  struct Opts {
    std::string tree, anim, out, names = "rigify", map;
    double tolerance = 2.0;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("export", "export the armature (and its animation) as BVH or glTF 2.0, or the tree as SWC, VTK PolyData or a 3D Slicer markups curve");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("--anim", o->anim, "ANIM.json (or a .bvh/.glb to convert); default: the rest pose");
  c->add_option("-o,--output", o->out, "rig.bvh | rig.glb | rig.gltf | tree.swc | tree.vtp | tree.mrk.json")->required();
  c->add_option("--tolerance", o->tolerance, "armature bend tolerance, mm")->capture_default_str();
  c->add_option("--names", o->names, "BVH bone names of a template rig: rigify (segments: forearm.L) or mixamo (mixamorig:LeftForeArm)")
      ->check(CLI::IsMember({"rigify", "mixamo"}))
      ->capture_default_str();
  c->add_option("--map", o->map, "with --anim CLIP.bvh of another skeleton: retarget through this joint map (.json)");
  add_switches(c, o->sw);
  c->callback([o] {
    const std::string& out = o->out;
    const bool tree_format = out.ends_with(".swc") || out.ends_with(".vtp") || out.ends_with(".mrk.json");
    if (!tree_format && !out.ends_with(".bvh") && !out.ends_with(".glb") && !out.ends_with(".gltf"))
      throw InvalidArgument("'" + out + "': export writes .bvh, .glb, .gltf, .swc, .vtp or .mrk.json");
    if (o->names == "mixamo" && !out.ends_with(".bvh")) throw InvalidArgument("--names mixamo goes with .bvh");
    if (tree_format && !o->anim.empty()) throw InvalidArgument("--anim goes with .bvh, .glb and .gltf, not with '" + out + "'");
    Timings t;
    const SkeletonTree rest = t.time("read", [&] { return read_tree(o->tree); });
    if (tree_format) {
      std::size_t curves = 0;
      t.time("write", [&] {
        if (out.ends_with(".swc")) write_swc(out, rest);
        else if (out.ends_with(".vtp")) write_tree_vtp(out, rest);
        else {
          const Network net = centerline_network(rest, PathOptions{});
          curves = net.branches.size();
          write_markups(out, net);
        }
      });
      if (o->sw.json) {
        nlohmann::json j = {{"command", "export"}, {"output", out}, {"nodes", rest.nodes.size()},
                            {"components", rest.components()}, {"timings", t.to_json()}};
        if (out.ends_with(".mrk.json")) j["curves"] = curves;
        print_json(j);
      }
      return;
    }
    ImportedClip ic;
    if (o->anim.empty()) {
      ic.rig = make_rig(rest, Animation{}, o->tolerance);
      ic.clip = rest_clip(ic.rig);
    } else {
      std::optional<JointMap> map;
      if (!o->map.empty()) map = read_joint_map(o->map);
      ic = t.time("load_animation", [&] { return load_clip(o->anim, rest, o->tolerance, 0, map, nullptr); });
    }
    t.time("write", [&] {
      if (out.ends_with(".bvh")) write_bvh(out, ic.rig, ic.clip, o->names == "mixamo" ? BoneNaming::mixamo : BoneNaming::rigify);
      else write_gltf(out, ic.rig, ic.clip);
    });
    if (o->sw.json)
      print_json({{"command", "export"}, {"output", out}, {"joints", ic.rig.armature.joints.size()},
                  {"frames", ic.clip.frames()}, {"fps", ic.clip.fps}, {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
