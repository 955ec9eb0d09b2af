#pragma once
// The .vxs file: a volume stored as its skeleton, or (where a skeleton does not pay) as its mask,
// entropy-coded, versioned and checksummed (docs/vxs-format.md has the byte layout).
//
// Two payloads:
//  - skeleton: the skeletal voxels (raster order, linear-index deltas as varints), their radii
//    (varints for chamfer metrics, float64 for the Euclidean one) and, for lossless skeletons,
//    the centre-of-maximal-ball flags; with the metric, thinness, alpha and culling the tree was
//    built with, so decompressing rebuilds the very tree `voxrig skeleton` builds (the MST is
//    unique and deterministic) and regrows the same object. [gagvani1998] §7 names this use.
//  - mask: the object voxels themselves as x-runs row by row; a row with as many run ends as the
//    row before is coded as the shifts of its ends (zigzag varints, mostly 0 and +-1 on smooth
//    objects), any other row as its run lengths. Exact for any mask.
//  - bits: the mask as one bit a voxel, for noise, where runs are short and rows unrelated.
//  - labels: every voxel's value, for label maps (and masks): codec/label_coder.hpp's context
//    model and arithmetic coder, with the voxel type, so that decompression gives the volume
//    back in its type. Version 2 (files of the other payloads stay version 1).
// Lossless mode codes both mask payloads and the labels payload of the mask (and, when asked, the
// lossless skeleton: regrowth == O exactly), and keeps the smallest; compress_labels() keeps a label map's
// values; lossy mode (a thinness) stores the skeleton only. The body is compressed
// (but for labels, whose arithmetic-coded body is stored as it is) with LZMA2, xz's coder (liblzma, preset 9: the bodies are kilobytes to a few hundred, where
// its ratio beats zstd's and zlib's and its speed costs milliseconds), without the .xz
// container, and the whole file is covered by a CRC-32 (zlib) at its end. The header is a few
// dozen bytes (geometry fields that hold their defaults are left out).
//
// Complexity: O(voxels) for the mask rows, O(n log n) for the tree on decompression; memory one
// mask plus the coded body. Decoding checks every count, index, run and radius against the
// grid before it writes, so a hostile file is refused with InvalidData, never read past.
// Deviations: the paper stores skeletons to compress but gives no format; this one is ours.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>
#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// The newest version this build writes and reads (2: the labels payload; the others are
/// written as version 1).
inline constexpr std::uint16_t kVxsVersion = 2;

enum class VxsPayload : std::uint8_t { mask = 1, skeleton = 2, bits = 3, labels = 4 };

struct CompressOptions {
  bool lossless = false;     // exact: the smallest coding of the mask
  /// Lossless mode: also code the lossless skeleton (the slowest candidate, and on every volume
  /// measured larger than the labels coding of the mask; its tree is rebuilt from the mask anyway).
  bool lossless_skeleton = false;
  SkeletonOptions skeleton;  // thinness and metric of the stored skeleton (lossless is set from above)
  TreeOptions tree;          // alpha and culling, stored so decompression rebuilds the same tree
  int preset = 9;            // xz preset, 0..9
  /// Lossless mode packs the rows and bits bodies at preset 1 first and skips their coding at
  /// `preset` where the labels body is under 0.7 of that (it cannot win there: preset 9 came
  /// within 0.85-0.92 of preset 1 on every mask measured). True codes every candidate at
  /// `preset`: the same file wherever the skip was right (the tests check it), slower.
  bool every_candidate = false;
  void validate() const;     // throws InvalidArgument
};

/// What a .vxs file says about itself.
/// The source record (Provenance: grid, metric, thinness, alpha, lossless, culling, object
/// voxels) the file keeps for tree_of(), and the file's own fields.
struct VxsInfo : Provenance {
  std::uint16_t version = kVxsVersion;
  VxsPayload payload = VxsPayload::mask;
  std::uint64_t skeletal_voxels = 0;  // 0 for a mask payload
  VoxelType type = VoxelType::u8;     // of the volume a labels payload holds (u8 otherwise)
  std::uint64_t body_bytes = 0;       // the coded body before xz
  std::uint64_t file_bytes = 0;
};

struct Compressed {
  std::vector<std::uint8_t> bytes;  // the whole file
  VxsInfo info;
  /// Sizes of the candidates coded (file bytes; 0 where not coded or skipped, see
  /// CompressOptions::every_candidate).
  std::uint64_t mask_candidate = 0, skeleton_candidate = 0, bits_candidate = 0, labels_candidate = 0;
};

/// Codes a mask (its geometry travels with it).
Compressed compress(const Mask& mask, const CompressOptions& opt = {}, Progress& progress = null_progress());

/// Codes every value of an integer volume, exactly (the labels payload): a label map, in its
/// voxel type. The object (what tree_of() skeletonises) is its non-zero voxels. InvalidArgument
/// for a float volume; opt.lossless must be set.
Compressed compress_labels(const AnyGrid& labels, const CompressOptions& opt = {}, Progress& progress = null_progress());

/// True when `volume` is an integer volume whose values are not just 0 and 1 (and it has at
/// most `max_values` of them): what `voxrig compress --lossless` keeps value for value.
bool keeps_labels(const AnyGrid& volume, std::size_t max_values = 65535);

struct Decompressed {
  VxsInfo info;
  Mask mask;                        // the object (regrown from the skeleton for that payload)
  std::optional<Skeleton> skeleton; // the stored skeleton (skeleton payload only)
  std::optional<AnyGrid> labels;    // the volume, in its type (labels payload only)
};

/// Decodes a whole file; throws InvalidData naming the fault (bad magic, truncated, checksum,
/// newer version, a count or index the grid cannot hold).
Decompressed decompress(std::span<const std::uint8_t> file, Progress& progress = null_progress());
/// Reads only the header (after checking the checksum).
VxsInfo vxs_info(std::span<const std::uint8_t> file);

/// The skeleton tree of a decoded file: the stored skeleton's, or that of the decoded mask
/// skeletonised with the stored options (both are what `voxrig skeleton` builds from the input).
SkeletonTree tree_of(const Decompressed& d, Progress& progress = null_progress());

/// File helpers: atomic write; read with a size limit of the memory budget. Throw IoError.
void write_vxs(const std::filesystem::path& path, const Compressed& c);
std::vector<std::uint8_t> read_vxs_bytes(const std::filesystem::path& path);
bool is_vxs_path(const std::filesystem::path& path);

/// The mask payloads alone (uncompressed bodies), for tests and benchmarks.
std::vector<std::uint8_t> encode_mask_rows(const Mask& mask);
Mask decode_mask_rows(std::span<const std::uint8_t> body, const Geometry& grid);
std::vector<std::uint8_t> encode_mask_bits(const Mask& mask);
Mask decode_mask_bits(std::span<const std::uint8_t> body, const Geometry& grid);

/// Sizes of the same mask in the formats a user would pick instead (bytes).
struct AnchorSizes {
  std::uint64_t raw = 0;        // uint8, one byte a voxel
  std::uint64_t gzip9 = 0;      // gzip -9 of the raw bytes (zlib, gzip wrapper)
  std::uint64_t xz9 = 0;        // xz -9 of the raw bytes (liblzma, CRC-64 check, as the xz tool)
  std::uint64_t nrrd_gzip = 0;  // a gzip-encoded .nrrd (ITK's writer)
  std::uint64_t vdb = 0;        // OpenVDB .vdb: a pruned bool grid, zip-compressed
};
AnchorSizes anchor_sizes(const Mask& mask);

}  // namespace voxrig
