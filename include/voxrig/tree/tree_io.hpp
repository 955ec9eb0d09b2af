#pragma once
// The skeleton-tree file ("voxrig-skeleton-tree", version 1), JSON.
//
// {"format": "voxrig-skeleton-tree", "version": 1,
//  "grid": {"dims": [nx,ny,nz], "spacing": [..], "origin": [..], "direction": [9 numbers]},
//  "metric": "chamfer345", "thinness": 2.0, "alpha": 0.9, "root": 0,
//  "nodes": [{"id": 0, "voxel": [i,j,k], "position": [x,y,z], "dt": 42, "parent": -1}, ...]}
// Extra fields written: lossless, cull_distance, roots, components, total_weight, object_voxels,
// and per node "world" (mm) and "cmb". docs/tree-format.md documents every field.
#include <filesystem>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

nlohmann::json tree_to_json(const SkeletonTree& tree);
/// The "rig" object of a rig file (docs/tree-format.md).
nlohmann::json rig_to_json(const TreeRig& rig);
/// Validates every field; errors name `source` and the place ("nodes[12].parent").
SkeletonTree tree_from_json(const nlohmann::json& j, const std::string& source = "tree");

/// Atomic write. Throws IoError.
void write_tree(const std::filesystem::path& path, const SkeletonTree& tree);
/// Writes straight to `path`, for a writer that stages a whole folder itself (AtomicOutput's
/// staging()). Throws IoError.
void write_tree_in_place(const std::filesystem::path& path, const SkeletonTree& tree);
/// Throws IoError (unreadable) or InvalidData (malformed, naming the file and the place).
SkeletonTree read_tree(const std::filesystem::path& path);
/// The grid, metric and skeleton options of any JSON object that carries them as a tree file
/// does (a label folder's index); InvalidData naming `source` and the field otherwise.
Provenance provenance_from_json(const nlohmann::json& j, const std::string& source);

}  // namespace voxrig
