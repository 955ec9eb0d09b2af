#include <iostream>
#include <utility>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/regrow/grey.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_reconstruct(CLI::App& app) {
  struct Opts {
    std::string tree, out, ball;
    InputOptions values;  // the rest volume for grey values
    bool forward = false, labels = false;
    double background = 0;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("reconstruct",
                               "regrow the volume from a skeleton tree (uint8 0/1, or grey values with --values)");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("-o,--output", o->out, "output volume on the tree's grid")->required();
  c->add_option("--ball", o->ball,
                "chamfer (the tree's chamfer mask, default for chamfer trees) | euclidean (default and "
                "only choice for Euclidean trees)")
      ->check(CLI::IsMember({"chamfer", "euclidean"}));
  c->add_option("--values", o->values.path,
                "rest-pose grey volume: write its values mapped onto the (posed) tree, in its voxel type");
  c->add_flag("--forward", o->forward,
              "with --values: the paper's forward mapping (rest voxels carried to the pose, averaged) "
              "instead of sampling the rest volume through each node's inverse map");
  c->add_flag("--labels", o->labels,
              "with --values LABELS: a label map, carried without blending (each voxel the label of its nearest rest "
              "voxel under the inverse map)")
      ->excludes("--forward");
  c->add_option("--background", o->background, "with --values: the value outside the object")->capture_default_str();
  add_raw_options(c, o->values);
  add_switches(c, o->sw);
  c->callback([o] {
    format_from_path(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const SkeletonTree tree = t.time("read", [&] { return read_tree(o->tree); });
    if (tree.metric.kind == MetricKind::euclidean && o->ball == "chamfer")
      throw InvalidArgument("'" + o->tree + "' has Euclidean radii (mm): it regrows Euclidean balls only");
    const RegrowOptions opt{.shape = o->ball == "euclidean" ? BallShape::euclidean : BallShape::chamfer345};
    if (o->values.path.empty() && (o->forward || o->labels || o->background != 0))
      throw InvalidArgument("--forward, --labels and --background go with --values REST_VOLUME");
    std::size_t n = 0;
    if (!o->values.path.empty()) {
      const AnyGrid rest = t.time("read_values", [&] { return read_source(o->values.source()); });
      const GreyOptions go{.mapping = o->forward ? ValueMapping::forward : ValueMapping::inverse,
                           .background = o->background, .labels = o->labels, .regrow = opt};
      Mask object;
      const AnyGrid v = t.time("values", [&] { return regrow_values(tree, rest, go, progress, &object); });
      progress.finish();
      t.time("write", [&] { write_volume(o->out, v); });
      n = count_nonzero(object);
    } else {
      Mask m = t.time("regrow", [&] { return reconstruct(tree, opt, progress); });
      progress.finish();
      n = count_nonzero(m);
      t.time("write", [&] { write_volume(o->out, AnyGrid(std::move(m))); });  // moved: no copy
    }
    if (o->sw.json) {
      print_json({{"command", "reconstruct"}, {"input", o->tree}, {"output", o->out},
                  {"nodes", tree.nodes.size()}, {"rebuilt_voxels", n}, {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << counted(tree.nodes.size(), "ball") << " -> " << counted(n, "voxel") << " -> " << o->out << "\n";
    }
  });
}

}  // namespace voxrig::cli
