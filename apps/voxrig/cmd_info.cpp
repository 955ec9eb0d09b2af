#include <iostream>

#include "common.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_info(CLI::App& app) {
  struct Opts {
    InputOptions in;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("info", "describe a volume (or a skeleton-tree .json)");
  c->add_option("input", o->in.path, "volume or TREE.json")->required();
  add_raw_options(c, o->in);
  add_segment_options(c, o->in);
  add_switches(c, o->sw);
  c->callback([o] {
    const std::string& p = o->in.path;
    Timings tm;
    if (is_tree_path(p)) {
      const SkeletonTree t = tm.time("read", [&] { return read_tree(p); });
      std::size_t leaves = 0, branches = 0;
      const auto adj = t.adjacency();
      for (const auto& a : adj) leaves += a.size() == 1, branches += a.size() > 2;
      nlohmann::json j = {{"input", p},
                          {"kind", "skeleton-tree"},
                          {"grid", geometry_json(t.grid)},
                          {"nodes", t.nodes.size()},
                          {"components", t.components()},
                          {"root", t.root},
                          {"leaves", leaves},
                          {"branch_nodes", branches},
                          {"thinness", t.thinness},
                          {"alpha", t.alpha},
                          {"lossless", t.lossless},
                          {"timings", tm.to_json()}};
      if (o->sw.json) {
        print_json(j);
      } else {
        std::cout << p << ": skeleton tree, " << t.nodes.size() << " nodes, " << t.components()
                  << " component(s), " << leaves << " leaves, " << branches << " branch nodes\n"
                  << "  grid " << t.grid.dims[0] << "x" << t.grid.dims[1] << "x" << t.grid.dims[2]
                  << ", thinness " << t.thinness << ", alpha " << t.alpha
                  << (t.lossless ? ", lossless" : "") << "\n";
      }
      return;
    }
    const AnyGrid v = tm.time("read", [&] { return load_volume(o->in); });
    const Geometry& g = geometry_of(v);
    const auto range = value_range(v);
    const Mask m = segment(v, o->in.rule());
    const std::size_t n = count_nonzero(m);
    const auto box = bounding_box(m);
    nlohmann::json j = {{"input", p},
                        {"kind", "volume"},
                        {"format", to_string(format_from_path(p))},
                        {"type", to_string(type_of(v))},
                        {"grid", geometry_json(g)},
                        {"voxels", g.voxel_count()},
                        {"min", range[0]},
                        {"max", range[1]},
                        {"object_voxels", n}};
    if (box) j["bounding_box"] = {{"lo", box->lo}, {"hi", box->hi}};
    else j["bounding_box"] = nullptr;
    j["timings"] = tm.to_json();
    if (o->sw.json) {
      print_json(j);
      return;
    }
    std::cout << p << ": " << to_string(format_from_path(p)) << ", " << to_string(type_of(v)) << ", "
              << g.dims[0] << "x" << g.dims[1] << "x" << g.dims[2] << " voxels\n"
              << "  spacing  " << g.spacing[0] << " " << g.spacing[1] << " " << g.spacing[2] << " mm\n"
              << "  origin   " << g.origin[0] << " " << g.origin[1] << " " << g.origin[2] << " mm\n"
              << "  direction";
    for (double d : g.direction) std::cout << " " << d;
    std::cout << "\n  values   " << range[0] << " .. " << range[1] << "\n"
              << "  object   " << n << " voxels";
    if (box)
      std::cout << " in [" << box->lo[0] << ".." << box->hi[0] << "] x [" << box->lo[1] << ".."
                << box->hi[1] << "] x [" << box->lo[2] << ".." << box->hi[2] << "]";
    std::cout << "\n";
  });
}

}  // namespace voxrig::cli
