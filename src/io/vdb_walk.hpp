// A walk of an OpenVDB file's layout before OpenVDB reads any of it.
//
// What it computes: which grid voxrig reads (the first float grid named "density", else the first
// float grid), and whether every length, count, offset and flag on the way to that grid's voxels
// is one that OpenVDB can read safely: the header, the file's and the grid's metadata, the grid
// descriptors, the transform, the tree's topology (root tiles and children, both levels of
// internal nodes, leaf masks) and every compressed block of the leaf buffers. It also sums the
// memory the tree will take once OpenVDB builds it, so that the memory budget is checked before
// OpenVDB allocates.
//
// Why: OpenVDB trusts its files. It sizes strings, metadata and buffers from lengths in the file
// (a 10 KB file made it allocate 2.2 GB), loops over tile and child counts from the file even
// after the stream has ended, reads a byte of the file into a `bool`, and copies an uncompressed
// block of the length the file claims into a buffer of the length the node needs. The walk
// refuses such a file with one line naming the field and its byte offset.
//
// The format, as OpenVDB 10 writes and reads it (io/Archive, io/GridDescriptor, MetaMap,
// math/Maps, tree/RootNode, tree/InternalNode, tree/LeafNode, io/Compression): a header (magic,
// format version, library version, a grid-offsets flag, a UUID), the file's metadata, a grid
// count, then per grid a descriptor (unique name, type, instance parent, three offsets) followed
// by the grid: its compression flags, metadata, transform, topology and leaf buffers.
//
// Deviations (stricter than OpenVDB, never looser): format versions before 222 (OpenVDB 2.0,
// 2013), files written without grid offsets (a raw stream) and instanced grids are refused; root
// keys must be aligned, in range, unique and in OpenVDB's own order; a leaf's mask in the buffers
// must count as many active voxels as its mask in the topology; blocks stored uncompressed must
// be exactly the node's size; blosc blocks must carry a header whose sizes match. Files OpenVDB
// writes meet all of it.
//
// Cost: one pass over the file's structure, O(nodes) small reads and seeks; voxel data is skipped,
// never decompressed. Memory: two bytes per leaf.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace voxrig::detail {

struct VdbGridPlan {
  std::string name;                // the grid's name, as OpenVDB's File::readGrid finds it
  std::uint64_t tree_bytes = 0;    // memory of the tree once read (nodes and leaf buffers)
  std::uint64_t leaves = 0, internal_nodes = 0, root_tiles = 0;
};

// Throws InvalidData naming the file, the field and its byte offset. Call openvdb::initialize()
// first (the walk asks OpenVDB's registries which metadata and grid types exist).
VdbGridPlan walk_vdb(const std::filesystem::path& path);

}  // namespace voxrig::detail
