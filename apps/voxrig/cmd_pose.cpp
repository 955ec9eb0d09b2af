#include <iostream>

#include "common.hpp"
#include "voxrig/pose/pose.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_pose(CLI::App& app) {
  struct Opts {
    std::string tree, pose, out;
    PoseOptions po;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("pose", "apply a pose (rotations, radius edits, new limbs, IK) to a tree");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("--pose", o->pose, "pose file (docs/pose-format.md)")->required();
  c->add_option("-o,--output", o->out, "posed tree file (.json)")->required();
  c->add_option("--tolerance", o->po.tolerance, "armature bend tolerance, mm")->capture_default_str();
  c->add_flag("--blend", o->po.blend, "blend bone transforms near joints (no cracks, no pile-up)");
  add_switches(c, o->sw);
  c->callback([o] {
    Timings t;
    const SkeletonTree rest = t.time("read", [&] { return read_tree(o->tree); });
    const Pose p = t.time("read", [&] { return read_pose(o->pose); });
    const SkeletonTree posed = t.time("pose", [&] { return apply_pose(rest, p, o->po); });
    t.time("write", [&] { write_tree(o->out, posed); });
    if (o->sw.json)
      print_json({{"command", "pose"}, {"tree", o->tree}, {"pose", o->pose}, {"output", o->out},
                  {"nodes", posed.nodes.size()}, {"added_nodes", posed.nodes.size() - rest.nodes.size()},
                  {"timings", t.to_json()}});
  });
}

}  // namespace voxrig::cli
