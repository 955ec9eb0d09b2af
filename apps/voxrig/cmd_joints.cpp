#include <cstdio>
#include <iostream>

#include "common.hpp"
#include "voxrig/path/path_io.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/tree/tree_io.hpp"

namespace voxrig::cli {

void register_joints(CLI::App& app) {
  struct Opts {
    std::string tree, graph;
    ArmatureOptions arm;
    OutputSwitches sw;
  };
  auto o = std::make_shared<Opts>();
  auto* c = app.add_subcommand("joints", "list the armature's joints (branch, end and bend nodes)");
  c->add_option("tree", o->tree, "skeleton-tree file (.json)")->required();
  c->add_option("--tolerance", o->arm.tolerance, "bend tolerance in mm (Douglas-Peucker)")->capture_default_str();
  c->add_option("--graph", o->graph, "also write the junction-and-end graph with branch lengths (.json)");
  add_switches(c, o->sw);
  c->callback([o] {
    if (!o->graph.empty() && !o->graph.ends_with(".json")) throw InvalidArgument("'" + o->graph + "': the graph is written as JSON (.json)");
    Timings tm;
    const SkeletonTree t = tm.time("read", [&] { return read_tree(o->tree); });
    const Armature a = tm.time("armature", [&] { return build_armature(t, o->arm); });
    if (!o->graph.empty()) tm.time("graph", [&] { write_graph(o->graph, t, centerline_network(t)); });
    const nlohmann::json js = joints_json(t, a);
    if (o->sw.json) {
      print_json({{"command", "joints"}, {"tree", o->tree}, {"tolerance", o->arm.tolerance}, {"dt_unit", t.metric.dt_unit()},
                  {"joints", js},
                  {"timings", tm.to_json()}});
      return;
    }
    // Radii in mm (and, for a chamfer tree, in its chamfer units too: the tree file's unit).
    const bool chamfer = t.metric.kind != MetricKind::euclidean;
    std::printf("%-16s %-7s %6s %22s %12s %s%4s  %s\n", "joint", "kind", "node", "position (ijk)", "radius (mm)",
                chamfer ? "  radius (chamfer units)" : "", "deg", "parent");
    for (const auto& j : js) {
      const auto& p = j["position"];
      char pos[64];
      std::snprintf(pos, sizeof pos, "%.1f %.1f %.1f", p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      char chamfer_radius[40] = "";
      if (chamfer) std::snprintf(chamfer_radius, sizeof chamfer_radius, "  %21.1f", j["radius"].get<double>());
      std::printf("%-16s %-7s %6d %22s %12.2f %s%4d  %s\n", j["name"].get<std::string>().c_str(),
                  j["kind"].get<std::string>().c_str(), j["node"].get<int>(), pos, j["radius_mm"].get<double>(),
                  chamfer_radius, j["degree"].get<int>(), j["parent"].is_null() ? "-" : j["parent"].get<std::string>().c_str());
    }
  });
}

}  // namespace voxrig::cli
