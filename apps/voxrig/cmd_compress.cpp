#include <iostream>

#include "common.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/codec/vxs.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

std::string payload_name(VxsPayload p) {
  return p == VxsPayload::mask ? "mask" : p == VxsPayload::bits ? "bits" : p == VxsPayload::labels ? "labels" : "skeleton";
}

void register_compress_only(CLI::App& app) {
  struct Opts {
    InputOptions in;
    std::string out, metric = "chamfer";
    CompressOptions co;
    std::optional<double> cull;
    bool no_anchors = false;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand(
      "compress",
      "store a volume's object as a .vxs file: its skeleton (lossy, --thinness) or, with --lossless, exactly "
      "(the smallest of the lossless skeleton and three codings of the mask); --lossless keeps a label map's "
      "labels (any integer volume that is not 0/1, unless --threshold or --label picks an object)");
  c->add_option("input", o->in.path, "input volume")->required();
  c->add_option("-o,--output", o->out, "output file (.vxs)")->required();
  auto* lossless = c->add_flag("--lossless", o->co.lossless, "exact: decompression gives the object voxel for voxel");
  c->add_option("--thinness", o->co.skeleton.thinness,
                "TP of the stored skeleton, in the DT's unit (default 2 chamfer units); higher is smaller and coarser")
      ->excludes(lossless);
  c->add_option("--alpha", o->co.tree.alpha, "connectivity of the tree decompression rebuilds, [0, 1]")
      ->capture_default_str();
  c->add_option("--cull", o->cull, "threshold culling of that tree (voxels)");
  c->add_flag("--try-skeleton", o->co.lossless_skeleton,
              "with --lossless: also code the lossless skeleton (slow, and rarely the smallest)")
      ->needs(lossless);
  c->add_flag("--no-anchors", o->no_anchors, "with --json: skip measuring gzip, xz, NRRD and VDB sizes");
  add_metric_option(c, o->metric);
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    if (!is_vxs_path(o->out)) throw InvalidArgument("the output of compress is a .vxs file: '" + o->out + "'");
    o->co.skeleton.metric = parse_metric_kind(o->metric);
    o->co.tree.cull_distance = o->cull;
    o->co.validate();
    check_not_input(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const VolumeSource src = o->in.source();
    const AnyGrid volume = read_source(src, &t);
    // A label map (no rule given) keeps its labels; otherwise the rule's object is stored.
    const bool labels = o->co.lossless && !o->in.threshold && !o->in.label && keeps_labels(volume);
    Mask m;
    if (!labels) m = object_of(volume, src, &t);
    const Compressed z = t.time("compress", [&] { return labels ? compress_labels(volume, o->co, progress) : compress(m, o->co, progress); });
    progress.finish();
    t.time("write", [&] { write_vxs(o->out, z); });
    if (o->sw.json) {
      nlohmann::json j = {{"command", "compress"},
                          {"input", o->in.path},
                          {"output", o->out},
                          {"lossless", z.info.lossless},
                          {"payload", payload_name(z.info.payload)},
                          {"bytes", z.bytes.size()},
                          {"body_bytes", z.info.body_bytes},
                          {"object_voxels", z.info.object_voxels},
                          {"skeletal_voxels", z.info.skeletal_voxels},
                          {"thinness", z.info.thinness},
                          {"metric", z.info.metric.name()},
                          {"grid", geometry_json(geometry_of(volume))}};
      if (z.info.lossless)
        j["candidates"] = {{"mask", z.mask_candidate}, {"bits", z.bits_candidate}, {"skeleton", z.skeleton_candidate},
                           {"labels", z.labels_candidate}};
      if (labels) j["type"] = std::string(to_string(z.info.type));
      if (!o->no_anchors && !labels) {
        const AnchorSizes a = t.time("anchors", [&] { return anchor_sizes(m); });
        j["anchors"] = {{"raw", a.raw}, {"gzip9", a.gzip9}, {"xz9", a.xz9}, {"nrrd_gzip", a.nrrd_gzip}, {"vdb", a.vdb}};
        const double smallest = double(std::min({a.gzip9, a.xz9, a.nrrd_gzip, a.vdb}));
        j["ratio_to_smallest_anchor"] = double(z.bytes.size()) / smallest;
        j["ratio_to_raw"] = double(z.bytes.size()) / double(a.raw);
      }
      j["timings"] = t.to_json();
      print_json(j);
    } else if (!o->sw.quiet) {
      std::cerr << z.info.object_voxels << " object voxels -> " << z.bytes.size() << " bytes ("
                << (z.info.lossless ? "lossless, " : "lossy, ") << payload_name(z.info.payload) << " payload) -> "
                << o->out << "\n";
    }
  });
}

void register_decompress(CLI::App& app) {
  struct Opts {
    std::string in, out;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("decompress",
                               "regrow a .vxs file into a volume (uint8 0/1 on its grid; a label map's labels in its "
                               "voxel type), or its skeleton tree (-o TREE.json)");
  c->add_option("input", o->in, "a .vxs file")->required();
  c->add_option("-o,--output", o->out, "output volume (.nrrd, .nii.gz, .mha, .vdb, ...) or tree (.json)")->required();
  add_switches(c, o->sw);
  c->callback([o] {
    const bool tree_out = is_tree_file(o->out);
    if (!tree_out) format_from_path(o->out);
    TerminalProgress progress(o->sw.quiet);
    Timings t;
    const auto bytes = t.time("read", [&] { return read_vxs_bytes(o->in); });
    Decompressed d;
    try {
      d = t.time("decompress", [&] { return decompress(bytes, progress); });
    } catch (const InvalidData& e) {
      throw InvalidData("'" + o->in + "': " + e.what());
    }
    std::size_t nodes = 0;
    if (tree_out) {
      const SkeletonTree tree = t.time("tree", [&] { return tree_of(d, progress); });
      nodes = tree.nodes.size();
      progress.finish();
      t.time("write", [&] { write_tree(o->out, tree); });
    } else {
      progress.finish();
      t.time("write", [&] { write_volume(o->out, d.labels ? *d.labels : AnyGrid(d.mask)); });
    }
    const std::size_t n = count_nonzero(d.mask);
    if (o->sw.json) {
      nlohmann::json j = {{"command", "decompress"},     {"input", o->in},
                          {"output", o->out},            {"version", d.info.version},
                          {"lossless", d.info.lossless}, {"payload", payload_name(d.info.payload)},
                          {"rebuilt_voxels", n},         {"object_voxels", d.info.object_voxels},
                          {"grid", geometry_json(d.info.grid)}};
      if (d.labels) j["type"] = std::string(to_string(d.info.type));
      if (tree_out) j["nodes"] = nodes;
      j["timings"] = t.to_json();
      print_json(j);
    } else if (!o->sw.quiet) {
      std::cerr << o->in << " -> " << (tree_out ? counted(nodes, "node") : counted(n, "voxel"))
                << " -> " << o->out << "\n";
    }
  });
}

}  // namespace

void register_compress(CLI::App& app) {
  register_compress_only(app);
  register_decompress(app);
}

}  // namespace voxrig::cli
