#pragma once
// Skeletons and centrelines in the files other tools read.
//
//  - SWC (neuron morphology: kimimaro, NEURON, neuTube, Vaa3D): one line per tree node,
//    "id type x y z radius parent", ids from 1 in the tree's order (a parent before its
//    children), world coordinates and radius in mm, parent -1 at the root; type 0 (undefined).
//    A forest writes one root per component.
//  - VTK PolyData XML (.vtp; ParaView, VTK, 3D Slicer, VMTK), the arrays in a raw appended
//    section (binary, little-endian, UInt64 block headers):
//      tree:    points = nodes (world mm), one line cell per tree edge; point arrays Radius (mm),
//               DT (the metric's unit), NodeId, ParentId, Component.
//      network: one polyline per branch, sampled along its centreline; point arrays Radius and
//               MaximumInscribedSphereRadius (VMTK's name, the same values, mm), Abscissa and
//               Abscissas (VMTK's name; mm from the network root), ParallelTransportNormals
//               (the samples' up vectors), FrenetTangent (the forward vectors); cell arrays
//               BranchId, ParentBranchId, Length (mm).
//    label networks: the networks of several labels in one file, the same arrays plus "Label"
//               (point and cell, Int64); branch ids run on across the labels, so they stay
//               unique (ParentBranchId follows).
//  - 3D Slicer markups (.mrk.json, schema v1.0.3): one "Curve" per network branch, named
//    "branch_<id>", control points every sample in LPS millimetres (voxrig's world frame is the
//    LPS frame ITK reads scans in), with the curve's length and mean radius as measurements.
//  - Branch table (.csv): one row per branch, the columns of Slicer's centerline table.
//  - Camera flights (.glb) are written by write_camera_gltf() (interchange/gltf.hpp).
#include <cstdint>
#include <filesystem>
#include <utility>
#include <vector>

#include "voxrig/path/network.hpp"

namespace voxrig {

/// SWC (7 columns: id type x y z radius parent, world mm, type 0), written atomically. Throws IoError.
void write_swc(const std::filesystem::path& path, const SkeletonTree& tree);
/// Writes straight to `path`, for a writer that stages a whole folder itself (AtomicOutput's
/// staging()): a label folder's thousands of files skip a staging folder each. Throws IoError.
void write_swc_in_place(const std::filesystem::path& path, const SkeletonTree& tree);
/// An SWC file back as a tree on `header`'s grid and metric (the grid the file's world
/// coordinates refer to): positions from world mm, DT = radius / the metric's mm per unit, the
/// voxel the nearest grid point. Ids may come in any order; a parent that is no id of the file
/// is an error. InvalidData naming the file and line for a malformed line, a cycle or no node.
SkeletonTree read_swc(const std::filesystem::path& path, const Provenance& header);
void write_tree_vtp(const std::filesystem::path& path, const SkeletonTree& tree);
void write_network_vtp(const std::filesystem::path& path, const Network& net);
void write_label_networks_vtp(const std::filesystem::path& path, const std::vector<std::pair<std::int64_t, Network>>& nets);
void write_branches_csv(const std::filesystem::path& path, const Network& net);
void write_markups(const std::filesystem::path& path, const Network& net);

}  // namespace voxrig
