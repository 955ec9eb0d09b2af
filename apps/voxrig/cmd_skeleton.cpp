#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/dt/chamfer345.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/pipeline/skeletonize.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

// One object's centreline as SWC: the object as a label map of one label, through the label path
// (pieces, dust, a root per piece).
void single_centerline(const InputOptions& in, const std::string& out, const LabelMapOptions& lo, const OutputSwitches& sw) {
  if (!out.ends_with(".swc")) throw InvalidArgument("'" + out + "': --format swc writes an .swc file");
  lo.validate();
  check_not_input(out);
  TerminalProgress progress(sw.quiet);
  Timings t;
  VolumeSource src = in.source();
  const AnyGrid v = read_source(src, &t);
  const AnyGrid object = t.time("segment", [&] { return AnyGrid(segment(v, src.rule)); });
  std::map<std::int64_t, LabelTree> one;
  try {
    one = label_trees(object, lo, progress, &t);
  } catch (const InvalidData&) {
    throw InvalidData("'" + in.path + "': the object is empty");
  }
  progress.finish();
  LabelTree& l = one.begin()->second;
  if (!l.skipped.empty()) throw InvalidData("'" + in.path + "': " + l.skipped);
  t.time("write", [&] { write_swc(out, l.tree); });
  if (sw.json) {
    print_json({{"command", "skeleton"}, {"input", in.path}, {"output", out}, {"format", "swc"},
                {"object_voxels", l.entry.voxels}, {"pieces", l.pieces}, {"dust_pieces", l.dust_pieces},
                {"skeletal_voxels", l.skeletal_voxels}, {"nodes", l.nodes}, {"roots", l.tree.roots.size()},
                {"length_mm", l.tree.total_weight}, {"timings", t.to_json()}});
  } else if (!sw.quiet) {
    std::cerr << l.entry.voxels << " object voxels in " << counted(std::uint64_t(l.pieces), "piece") << " -> "
              << counted(std::uint64_t(l.nodes), "centreline node") << " -> " << out << "\n";
  }
}

}  // namespace

void register_skeleton(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, method = "two-pass", metric = "chamfer", format;
    long long dust = 0;
    CenterlineTreeOptions centerline;
    SkeletonOptions skel;
    TreeOptions tree;
    std::optional<double> cull;
    LabelFlags labels;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("skeleton", "skeletal voxels and the skeleton tree -> TREE.json");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "skeleton-tree file (.json) or centreline (.swc), or a folder with --all-labels")
      ->required();
  c->add_option("--format", o->format,
                "json: the skeleton tree (default); swc: one tree-shaped centreline per piece (pruned, resampled), as "
                "neuron tools read it (default for -o NAME.swc)")
      ->check(CLI::IsMember({"json", "swc"}));
  c->add_option("--dust", o->dust, "labels, and pieces of a label, under this many voxels get no skeleton (--all-labels or swc)");
  c->add_option("--significance", o->centerline.significance,
                "swc: leaf branches whose balls stick out of the rest of the tree's by fewer than this many radii of their fork are pruned")
      ->capture_default_str();
  c->add_option("--resample", o->centerline.step, "swc: a node every this many radii along the centreline")
      ->capture_default_str();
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
    if (o->dust < 0) throw InvalidArgument("--dust must be a number of voxels >= 0, not " + std::to_string(o->dust));
    const bool swc = o->format == "swc" || (o->format.empty() && o->out.ends_with(".swc"));
    if (swc && o->skel.lossless)
      throw InvalidArgument("--format swc writes centrelines, which leave out the lossless skeleton's balls: drop --lossless");
    LabelMapOptions lo;
    lo.skeleton = o->skel;
    lo.tree = o->tree;
    lo.dust = std::uint64_t(o->dust);
    if (swc) lo.centerline = o->centerline;
    if (o->labels.on()) return run_label_folder("skeleton", o->in, o->out, o->labels, lo, o->sw);
    if (swc) return single_centerline(o->in, o->out, lo, o->sw);
    if (o->format == "json" && o->out.ends_with(".swc"))
      throw InvalidArgument("'" + o->out + "': --format json writes a tree file (.json)");
    if (o->dust > 0) throw InvalidArgument("--dust applies to --all-labels and to --format swc");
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
