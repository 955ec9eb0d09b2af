#pragma once
// voxrig's own files for centrelines (JSON):
//
// The path file ("voxrig-path", version 1):
//   {"format": "voxrig-path", "version": 1, "length_mm": L, "step_mm": S,
//    "from_node": a, "to_node": b, "chord_mm": D, "tortuosity": L/D - 1,
//    "mean_radius_mm": .., "min_radius_mm": .., "max_radius_mm": .., "mean_curvature_per_mm": ..,
//    "max_up_turn_deg": .., "adjusted_points": n, "samples_outside_balls": m, "nodes": [tree node ids],
//    "samples": [{"index": [i,j,k], "world": [x,y,z], "radius_mm": r, "s_mm": s,
//                 "forward": [..], "up": [..]}, ...]}
//   index is real-valued index space, world and the vectors are world axes (mm); forward and up
//   are orthonormal.
// The graph file ("voxrig-graph", version 1): the network's ends and junctions and the branches
// between them:
//   {"format": "voxrig-graph", "version": 1,
//    "vertices": [{"id": 0, "node": n, "kind": "end"|"junction", "degree": d, "index": [..],
//                  "world": [..], "radius_mm": r}, ...],
//    "edges": [{"id": b, "parent": p|-1, "from": v, "to": w, "length_mm": L, "mean_radius_mm": ..,
//               "min_radius_mm": .., "max_radius_mm": .., "tortuosity": .., "nodes": n}, ...]}
#include <filesystem>

#include <nlohmann/json_fwd.hpp>

#include "voxrig/path/network.hpp"

namespace voxrig {

nlohmann::json path_to_json(const Centerline& c, double step_mm);
/// Atomic write. Throws IoError.
void write_path(const std::filesystem::path& path, const Centerline& c, double step_mm);

nlohmann::json graph_to_json(const SkeletonTree& tree, const Network& net);
void write_graph(const std::filesystem::path& path, const SkeletonTree& tree, const Network& net);

}  // namespace voxrig
