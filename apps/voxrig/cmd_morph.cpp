#include <iostream>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/morph/morph.hpp"
#include "voxrig/pipeline/animate.hpp"
#include "voxrig/regrow/reconstruct.hpp"

namespace voxrig::cli {

void register_morph(CLI::App& app) {
  struct Opts {
    InputOptions a, b;
    std::string dir, format = "nrrd", correspondence, metric = "chamfer";
    int frames = 0;
    SkeletonOptions skel;
    TreeOptions tree;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("morph",
                               "in-between volumes from A to B through their skeletons: DIR/frame_0001 (A) ... "
                               "frame_000N (B)");
  c->add_option("a", o->a.path, "first volume")->required();
  c->add_option("b", o->b.path, "last volume, on the same grid")->required();
  c->add_option("--frames", o->frames, "number of frames, >= 2 (the first is A, the last B)")->required();
  c->add_option("-o,--output", o->dir, "output folder")->required();
  c->add_flag("--lossless", o->skel.lossless, "lossless skeletons: the first frame is A and the last B exactly");
  c->add_option("--correspondence", o->correspondence,
                "JSON file of node pairs [[node of A, node of B], ...] (ids of their skeleton trees) to keep");
  c->add_option("--format", o->format, "frame format: nrrd | vdb | nii")->capture_default_str();
  c->add_option("--thinness", o->skel.thinness, "TP of both skeletons, in the DT's unit (default 2 chamfer units)");
  c->add_option("--alpha", o->tree.alpha, "connectivity of both trees, [0, 1]")->capture_default_str();
  add_metric_option(c, o->metric);
  add_segment_options(c, o->a);
  add_switches(c, o->sw);
  c->callback([o] {
    if (o->frames < 2 || o->frames > 100000) throw InvalidArgument("--frames must be 2 .. 100000");
    const std::string ext = frame_extension(o->format);
    o->skel.metric = parse_metric_kind(o->metric);
    o->skel.validate();
    o->tree.validate();
    o->b.threshold = o->a.threshold, o->b.label = o->a.label;
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const std::vector<std::array<int, 2>> user =
        o->correspondence.empty() ? std::vector<std::array<int, 2>>{}
                                  : t.time("read", [&] { return read_correspondence(o->correspondence); });
    const AnyGrid va = read_source(o->a.source(), &t);
    const AnyGrid vb = read_source(o->b.source(), &t);
    if (!(geometry_of(va) == geometry_of(vb)))
      throw InvalidData("'" + o->a.path + "' and '" + o->b.path +
                        "' are on different grids (dims, spacing, origin or direction): resample one onto the "
                        "other first (voxrig morph needs one grid)");
    const Mask ma = t.time("segment", [&] { return segment(va, o->a.rule()); });
    const Mask mb = t.time("segment", [&] { return segment(vb, o->b.rule()); });
    const Skeleton sa = skeleton_from_mask(ma, o->skel, progress, &t, o->a.path);
    const Skeleton sb = skeleton_from_mask(mb, o->skel, progress, &t, o->b.path);
    MorphPairing p = t.time("tree", [&] {
      return pair_nodes(build_skeleton_tree(sa, o->tree, progress), build_skeleton_tree(sb, o->tree, progress), ma, mb, user);
    });
    std::vector<std::size_t> voxels, comps;
    std::vector<double> dice;
    Mask prev;
    Quality first, last;  // the end frames against A and B
    write_frame_files(
        o->dir, ext, o->frames,
        [&](int f, const std::filesystem::path& file) {
          const double s = double(f) / double(o->frames - 1);
          const Mask m = t.time("regrow", [&] { return morph_frame(p, s); });
          if (f > 0) dice.push_back(compare(prev, m).dice);
          if (f == 0) first = compare(ma, m);
          if (f + 1 == o->frames) last = compare(mb, m);
          voxels.push_back(count_nonzero(m));
          comps.push_back(count_components(m));
          t.time("write", [&] { write_volume(file, AnyGrid(m)); });
          prev = m;
          progress.update("morph", double(f + 1) / o->frames);
        },
        {}, progress);
    progress.finish();
    if (o->sw.json) {
      print_json({{"command", "morph"},
                  {"a", o->a.path},
                  {"b", o->b.path},
                  {"output", o->dir},
                  {"frames", o->frames},
                  {"format", o->format},
                  {"lossless", o->skel.lossless},
                  {"nodes_a", p.a.nodes.size()},
                  {"nodes_b", p.b.nodes.size()},
                  {"pairs", p.pairs.size()},
                  {"user_pairs", p.user_pairs},
                  {"dice_a_b", compare(ma, mb).dice},
                  {"first_frame_dice_to_a", first.dice},
                  {"last_frame_dice_to_b", last.dice},
                  {"successive_dice", dice},
                  {"frame_voxels", voxels},
                  {"frame_components", comps},
                  {"timings", t.to_json()}});
    } else if (!o->sw.quiet) {
      std::cerr << p.a.nodes.size() << " + " << p.b.nodes.size() << " nodes, " << p.pairs.size() << " pairs -> "
                << o->frames << " frames -> " << o->dir << "/frame_0001" << ext << "\n";
    }
  });
}

}  // namespace voxrig::cli
