#include "voxrig/path/path_io.hpp"

#include <nlohmann/json.hpp>

#include "voxrig/core/atomic_file.hpp"

namespace voxrig {

namespace {
nlohmann::json vec(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
}  // namespace

nlohmann::json path_to_json(const Centerline& c, double step_mm) {
  nlohmann::json samples = nlohmann::json::array();
  for (const PathSample& p : c.samples)
    samples.push_back({{"index", vec(p.index)},
                       {"world", vec(p.world)},
                       {"radius_mm", p.radius_mm},
                       {"s_mm", p.s_mm},
                       {"forward", vec(p.forward)},
                       {"up", vec(p.up)}});
  return {{"format", "voxrig-path"},
          {"version", 1},
          {"length_mm", c.length_mm},
          {"step_mm", step_mm},
          {"from_node", c.nodes.front()},
          {"to_node", c.nodes.back()},
          {"chord_mm", c.chord_mm},
          {"tortuosity", c.tortuosity()},
          {"mean_radius_mm", c.mean_radius_mm},
          {"min_radius_mm", c.min_radius_mm},
          {"max_radius_mm", c.max_radius_mm},
          {"mean_curvature_per_mm", c.mean_curvature},
          {"max_up_turn_deg", c.max_turn_deg},
          {"adjusted_points", c.adjusted},
          {"samples_outside_balls", c.outside_balls},
          {"nodes", c.nodes},
          {"samples", std::move(samples)}};
}

void write_path(const std::filesystem::path& path, const Centerline& c, double step_mm) {
  write_text_file(path, path_to_json(c, step_mm).dump(1) + "\n");
}

nlohmann::json graph_to_json(const SkeletonTree& t, const Network& net) {
  nlohmann::json vs = nlohmann::json::array(), es = nlohmann::json::array();
  const double mm = t.metric.unit_mm(t.grid);
  for (std::size_t i = 0; i < net.vertices.size(); ++i) {
    const NetworkVertex& v = net.vertices[i];
    const TreeNode& n = t.nodes[std::size_t(v.node)];
    vs.push_back({{"id", i},
                  {"node", v.node},
                  {"kind", v.kind},
                  {"degree", v.degree},
                  {"index", vec(n.position)},
                  {"world", vec(t.grid.index_to_world(n.position))},
                  {"radius_mm", n.dt * mm}});
  }
  for (const NetworkBranch& b : net.branches)
    es.push_back({{"id", b.id},
                  {"parent", b.parent},
                  {"from", b.from},
                  {"to", b.to},
                  {"length_mm", b.line.length_mm},
                  {"mean_radius_mm", b.line.mean_radius_mm},
                  {"min_radius_mm", b.line.min_radius_mm},
                  {"max_radius_mm", b.line.max_radius_mm},
                  {"tortuosity", b.line.tortuosity()},
                  {"nodes", b.line.nodes.size()}});
  return {{"format", "voxrig-graph"}, {"version", 1}, {"roots", net.roots}, {"vertices", vs}, {"edges", es}};
}

void write_graph(const std::filesystem::path& path, const SkeletonTree& tree, const Network& net) {
  write_text_file(path, graph_to_json(tree, net).dump(1) + "\n");
}

}  // namespace voxrig
