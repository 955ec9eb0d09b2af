#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_skeleton(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, method = "two-pass", metric = "chamfer";
    SkeletonOptions skel;
    TreeOptions tree;
    std::optional<double> cull;
    LabelFlags labels;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("skeleton", "skeletal voxels and the skeleton tree -> TREE.json");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "skeleton-tree file (.json), or a folder with --all-labels")->required();
  c->add_option("--thinness", o->skel.thinness,
                "TP in the DT's unit: chamfer units in [0, 4.077) (default 2), or mm for euclidean "
                "(default 2/3 of the smallest spacing); higher gives a thinner skeleton");
  c->add_option("--alpha", o->tree.alpha,
                "connectivity: weight of distance against DT difference, [0, 1]")
      ->capture_default_str();
  c->add_flag("--lossless", o->skel.lossless,
              "add the centres of maximal balls: regrowth equals the object exactly");
  c->add_option("--cull", o->cull,
                "threshold culling: drop edges longer than this (voxels); may leave a forest");
  c->add_option("--method", o->method, "chamfer distance transform: two-pass | peel")
      ->check(CLI::IsMember({"two-pass", "peel"}));
  add_metric_option(c, o->metric);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_label_flags(c, o->labels, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    o->skel.method = o->method == "peel" ? DistanceMethod::peel : DistanceMethod::two_pass;
    o->skel.metric = parse_metric_kind(o->metric);
    o->tree.cull_distance = o->cull;
    if (o->labels.on()) {
      LabelMapOptions lo;
      lo.skeleton = o->skel;
      lo.tree = o->tree;
      return run_label_folder("skeleton", o->in, o->out, o->labels, lo, o->sw);
    }
    o->skel.validate();
    o->tree.validate();
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const Skeleton s = skeleton_from_source(o->in.source(), o->skel, progress, &t);
    const SkeletonTree tree = t.time("tree", [&] { return build_skeleton_tree(s, o->tree, progress); });
    progress.finish();
    t.time("write", [&] { write_tree(o->out, tree); });
    if (o->sw.json) {
      print_json({{"command", "skeleton"},
                  {"input", o->in.path},
                  {"output", o->out},
                  {"object_voxels", s.object_voxels},
                  {"skeletal_voxels", s.voxels.size()},
                  {"thinness_voxels", s.thinness_voxels},
                  {"cmb_voxels", s.cmb_voxels},
                  {"thinness", s.thinness},
                  {"metric", s.metric.name()},
                  {"dt_unit", s.metric.dt_unit()},
                  {"dt_unit_mm", s.metric.unit_mm(s.grid)},
                  {"alpha", o->tree.alpha},
                  {"lossless", o->skel.lossless},
                  {"components", tree.components()},
                  {"root", tree.root},
                  {"total_weight", tree.total_weight},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << s.object_voxels << " object voxels -> " << s.voxels.size() << " skeletal voxels, "
                << tree.components() << " component(s)"
                << (tree.components() > 1 ? " (culling left a forest)" : "") << " -> " << o->out
                << "\n";
    }
  });
}

}  // namespace voxrig::cli
