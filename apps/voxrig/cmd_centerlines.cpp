#include <tbb/parallel_for.h>

#include <atomic>
#include <algorithm>
#include <cstdio>
#include <optional>

#include "common.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/path/centerline_formats.hpp"
#include "voxrig/path/network.hpp"
#include "voxrig/pipeline/labels.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

namespace {

struct Opts {
  std::string tree, out, csv;
  PathOptions path;
  bool step_given = false;
  OutputSwitches sw;
};

// Every label of a label folder into one network file.
void label_centerlines(const Opts& o, Timings& t) {
  if (!o.csv.empty()) throw InvalidArgument("--csv takes one tree; a label folder's branches are in the .vtp's cells");
  const LabelFolder folder = t.time("read", [&] { return read_label_folder(o.tree); });
  // A folder of thousands of labels: samples every 2 voxels unless told (0.5 mm samples on a
  // connectomics cutout are gigabytes of points for no more shape).
  PathOptions path = o.path;
  if (!o.step_given) {
    const auto& sp = folder.header.grid.spacing;
    path.step = std::max(path.step, 2 * std::min({sp[0], sp[1], sp[2]}));
  }
  // The labels in parallel, each read and sampled on its own; the networks are kept in label order.
  std::vector<std::optional<Network>> per(folder.labels.size());
  std::atomic<std::size_t> done{0};
  TerminalProgress progress(o.sw.quiet);
  t.time("network", [&] {
    tbb::parallel_for(std::size_t(0), folder.labels.size(), [&](std::size_t i) {
      progress.check();
      const LabelTree& l = folder.labels[i];
      if (l.skipped.empty()) per[i] = centerline_network(read_label_tree(folder, l), path, !folder.swc);
      progress.update("centrelines", double(++done) / double(folder.labels.size()));
    });
  });
  progress.finish();
  std::vector<std::pair<std::int64_t, Network>> nets;
  std::size_t branches = 0, single = 0, skipped = 0;
  for (std::size_t i = 0; i < per.size(); ++i) {
    if (!per[i]) {
      ++skipped;
      continue;
    }
    if (per[i]->branches.empty()) {
      ++single;
      continue;
    }
    branches += per[i]->branches.size();
    nets.emplace_back(folder.labels[i].entry.label, std::move(*per[i]));
  }
  if (nets.empty()) throw InvalidData("'" + o.tree + "': no label's tree has a branch: nothing to write");
  t.time("write", [&] { write_label_networks_vtp(o.out, nets); });
  if (o.sw.json) {
    print_json({{"command", "centerlines"}, {"tree", o.tree}, {"output", o.out}, {"labels", nets.size()},
                {"single_node_labels", single}, {"skipped_labels", skipped}, {"branches", branches}, {"step_mm", path.step},
                {"timings", t.to_json()}});
  } else if (!o.sw.quiet) {
    std::printf("%zu labels, %zu branches", nets.size(), branches);
    if (single) std::printf(" (%zu labels with a single node left out)", single);
    std::printf("\n  wrote %s\n", o.out.c_str());
  }
}

}  // namespace

void register_centerlines(CLI::App& app) {
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("centerlines", "every branch of the pruned skeleton tree as centrelines: VTK PolyData "
                                              "(.vtp) with radii and frames, and a branch table");
  c->add_option("tree", o->tree,
                "skeleton-tree file (.json), or a label folder (skeleton/rig --all-labels): one .vtp for all its labels, "
                "with a Label array")
      ->required();
  c->add_option("-o,--output", o->out, "network file (.vtp)")->required();
  c->add_option("--csv", o->csv, "also write one row per branch (.csv)");
  add_path_options(c, o->path);
  add_switches(c, o->sw);
  c->callback([o, c] {
    o->path.validate();
    o->step_given = c->count("--step") > 0;
    if (!o->out.ends_with(".vtp")) throw InvalidArgument("'" + o->out + "': the network is written as VTK PolyData (.vtp)");
    if (!o->csv.empty() && !o->csv.ends_with(".csv")) throw InvalidArgument("'" + o->csv + "': the branch table is a .csv file");
    Timings t;
    if (is_label_folder(o->tree)) return label_centerlines(*o, t);
    const SkeletonTree tree = t.time("read", [&] { return read_tree(o->tree); });
    const Network net = t.time("network", [&] { return centerline_network(tree, o->path); });
    if (net.branches.empty()) throw InvalidData("'" + o->tree + "': the tree has a single node: no branch to write");
    t.time("write", [&] {
      write_network_vtp(o->out, net);
      if (!o->csv.empty()) write_branches_csv(o->csv, net);
    });
    double total = 0;
    std::size_t ends = 0, junctions = 0, samples = 0;
    for (const auto& b : net.branches) total += b.line.length_mm, samples += b.line.samples.size();
    for (const auto& v : net.vertices) (v.kind == "end" ? ends : junctions)++;
    if (o->sw.json) {
      print_json({{"command", "centerlines"}, {"tree", o->tree}, {"output", o->out}, {"csv", o->csv},
                  {"branches", net.branches.size()}, {"ends", ends}, {"junctions", junctions}, {"samples", samples},
                  {"total_length_mm", total}, {"timings", t.to_json()}});
      return;
    }
    if (o->sw.quiet) return;
    std::printf("%zu branches (%zu ends, %zu junctions), %.1f mm of centreline in %zu samples\n", net.branches.size(), ends,
                junctions, total, samples);
    std::printf("  wrote %s%s%s\n", o->out.c_str(), o->csv.empty() ? "" : ", ", o->csv.c_str());
  });
}

}  // namespace voxrig::cli
