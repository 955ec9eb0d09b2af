#pragma once
// From a scan to its skeleton tree: read -> segment -> distance transform -> skeletal voxels ->
// tree, as the one set of functions every front end calls (the voxrig commands, and any program
// built on the library), with the same checks, the same error messages and the same stage timings.
//
// Computes: the object a SegmentRule picks out of a volume; its distance transform on the metric
// SkeletonOptions names (the <3,4,5> chamfer DT, weights following anisotropic spacing, or the
// exact Euclidean DT in mm); the skeletal voxels chosen by the thinness parameter
// (skeleton/thinness.hpp); their skeleton tree, the exact minimum spanning tree
// (tree/skeleton_tree.hpp). The method and its citations are in docs/method.md.
// Complexity: that of the stages: O(N) for reading, segmenting and the DT of N voxels, O(N) for
// the thinness test, O(S log^2 S) typical for the tree of S skeletal voxels.
// Deviations: none from the stages. An empty object and an empty skeleton are errors
// (InvalidData, naming the cause and what to change) instead of empty results, and the thinness is
// checked against its metric's bound before any work. Options are checked once, where they enter:
// the functions taking SkeletonOptions resolve them (SkeletonOptions::resolve) and hand the
// ResolvedSkeleton to the steps, which check nothing again.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/core/segment.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/io/volume_io.hpp"
#include "voxrig/rig/rig.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// A volume file, how to read it and which of its voxels are the object.
struct VolumeSource {
  std::string path;
  ReadOptions read;
  SegmentRule rule = SegmentRule::positive();
};

/// True when `path` names a skeleton-tree file (".json") rather than a volume.
bool is_tree_file(std::string_view path);

/// The volume as stored (stage "read").
AnyGrid read_source(const VolumeSource& src, Timings* timings = nullptr);

/// The object as a 0/1 mask (stages "read", "segment"). InvalidData when it is empty.
Mask mask_from_source(const VolumeSource& src, Timings* timings = nullptr);
/// The same for the source's volume already read (stage "segment").
Mask object_of(const AnyGrid& volume, const VolumeSource& src, Timings* timings = nullptr);

/// What a front end's input flags say about a volume file: the raw layout (only for raw samples),
/// an explicit spacing, the DICOM series, and the segmentation rule. The CLI, the editor and the
/// Python module fill one of these and call source_for(), so they accept and refuse the same.
struct SourceRequest {
  std::string path;
  std::vector<int> dims;         // raw samples: NX, NY, NZ
  std::string type;              // raw samples: uint8, int16, float32, ...
  std::vector<double> spacing;   // raw samples (default 1,1,1), TIFF stacks, or an override
  bool big_endian = false;       // raw samples
  std::size_t header_bytes = 0;  // raw samples
  std::string series;            // a DICOM folder holding several series
  std::optional<double> threshold;  // object = value >= threshold
  std::optional<double> label;      // object = value == label
};

/// What a front end calls the request's fields, for its error messages: the CLI's flags
/// ("--dims"), or the Python module's keywords (the defaults).
struct SourceFieldNames {
  std::string dims = "dims", type = "type", spacing = "spacing", big_endian = "big_endian",
              header_bytes = "header_bytes", threshold = "threshold", label = "label";
};

/// The read options and rule of a request. A file given dims or a type, or named *.raw, is raw
/// samples and needs both; raw-only fields on another format, a spacing of other than three
/// numbers, non-positive dims and a threshold together with a label are InvalidArgument, whose
/// messages name the fields as `names` does.
VolumeSource source_for(const SourceRequest& req, const SourceFieldNames& names = {});

/// The DT of a mask on the resolved options' metric (distance_field(), stage "distance";
/// opt.thinness is not used). InvalidData for an empty object. Resolve with SkeletonOptions::resolve(mask.geometry()).
ObjectField field_from_mask(Mask mask, const ResolvedSkeleton& opt, Progress& progress = null_progress(),
                            Timings* timings = nullptr, std::string_view name = "the volume");

/// The skeleton of a kept field (stage "skeleton"): skeleton_from_mask() without the DT, at the
/// resolved TP; InvalidArgument when `opt` was resolved on another metric than the field's.
/// InvalidData when no voxel passes.
Skeleton skeleton_from_field(const ObjectField& field, const ResolvedSkeleton& opt,
                             Progress& progress = null_progress(), Timings* timings = nullptr);

/// The skeleton of a mask (stages "distance", "skeleton"): the options resolved once on the mask's
/// grid, then the DT and the thinness test. `name` is what the error messages call the input (a
/// file name). InvalidData for an empty object or when no voxel passes the thinness.
Skeleton skeleton_from_mask(const Mask& mask, const SkeletonOptions& opt, Progress& progress = null_progress(),
                            Timings* timings = nullptr, std::string_view name = "the volume");

/// The same after segmenting a volume already read (stage "segment" first).
Skeleton skeleton_from_grid(const AnyGrid& volume, const SegmentRule& rule, const SkeletonOptions& opt,
                            Progress& progress = null_progress(), Timings* timings = nullptr,
                            std::string_view name = "the volume");

/// The same from a file (stage "read" first).
Skeleton skeleton_from_source(const VolumeSource& src, const SkeletonOptions& opt, Progress& progress = null_progress(),
                              Timings* timings = nullptr);

// ---- Volumes held in chunks ----------------------------------------------------------------------
// The thinness test and the <3,4,5> centre-of-maximal-ball test read a voxel's 26 neighbours only,
// so a chunked driver (voxrig.dask) runs them block by block on the exact DT with a one-voxel
// halo, and merges the blocks' voxels: the same Skeleton as skeleton_from_mask(). Lossless mode
// on other metrics needs the whole volume (its medial axis and its covering check are global) and
// is refused here.

/// The checks skeleton_of_block() makes, for a driver to make before any work: the options
/// resolved on metric m (the thinness against its bound), and lossless mode only on <3,4,5>.
/// Throws InvalidArgument.
ResolvedSkeleton check_block_options(const Metric& m, const SkeletonOptions& opt);

/// The skeletal voxels of one block's interior. `dims` include the one-voxel halo (0 where it lies
/// outside the grid), [z][y][x]; `origin` is the full-grid index of the first interior voxel;
/// `grid` the whole volume's geometry. Chamfer: `d` in chamfer units computed with `weights`.
/// Only interior voxels are tested and counted.
Skeleton skeleton_of_block(const Geometry& grid, const Index3& origin, const Index3& dims, const std::uint16_t* d,
                           const ChamferWeights& weights, const SkeletonOptions& opt);
/// The same on the squared Euclidean DT (mm^2), for grid's spacing.
Skeleton skeleton_of_block(const Geometry& grid, const Index3& origin, const Index3& dims, const double* d2,
                           const SkeletonOptions& opt);

/// The whole volume's skeleton from its blocks' (in any order; each block's voxels once): voxels in
/// raster order, counts summed, and skeleton_from_mask()'s errors for an empty object and an empty
/// skeleton. InvalidArgument when the parts disagree on the grid, metric or thinness.
Skeleton merge_block_skeletons(std::vector<Skeleton> parts, std::string_view name = "the volume");

/// The object a rig bridges through: the field's mask and its rest DT (the metric's unit, as the
/// tree's radii). The field must outlive the result.
RestObject rest_object(const ObjectField& field);

/// How noisy an object's surface is, by its skeleton: the share of skeletal voxels whose ball is
/// one voxel (a radius of at most the least spacing), and those per 100 faces of the surface
/// (filter.hpp, boundary_faces). Voxel-scale speckle makes a crust of one-voxel balls along the
/// surface. Measured (cavities filled) on characters, insects, tubes and connectomics cells:
/// clean shapes 0.00-0.06 and 0.00-0.08; thin clean cells (spines of one voxel) 0.31-0.34 and
/// 1.1-1.2; thresholded noisy scans 0.09-0.89 and 0.14-6.3. `noisy`: a share of at least 0.45
/// or at least 2.5 per 100 faces, on a skeleton of 50 voxels or more; `rough`: at least 0.12 per
/// 100 faces (half again the clean shapes' most).
struct SurfaceNoise {
  double one_voxel_share = 0, one_voxel_per_100_faces = 0;
  bool noisy = false, rough = false;
};
SurfaceNoise surface_noise(const Skeleton& skeleton, const Mask& object);

/// The field a rig is made from and the rig made on it, as every front end makes them. The
/// mask's enclosed cavities of at most rig.fill_cavities voxels are filled (stage "cavities"),
/// then its DT, skeleton, tree and rig are made (stages "distance" .. "rig"). With rig.denoise
/// automatic, the object's majority vote (filter.hpp, majority_filter; its cavities filled
/// again) is rigged instead where the surface is noisy (surface_noise()), and where it is rough
/// and no template fits the object (automatic) or the forced one fails: there the vote's rig is
/// kept when a template fits it. `on` always rigs the vote, `off` never. A borrowed mask (a
/// NumPy array) is copied before it is written. stats: the rig's, cavities_filled, denoised and
/// the measures of the object's own surface.
struct RigField {
  ObjectField field;  // the rigged object's
  SkeletonTree rig;
  bool own = true;    // the field is the input mask's own (nothing filled, no vote)
};
/// `make`, when given, turns a field and its skeleton into the rig (a label folder's, which
/// builds its tree on the whole grid's indexes); by default the tree and the rig of the field.
using RigMaker = std::function<SkeletonTree(const ObjectField& field, Skeleton skeleton, RigStats* stats)>;
RigField rig_field(Mask mask, const ResolvedSkeleton& skeleton, const TreeOptions& tree, const RigOptions& rig,
                   Progress& progress = null_progress(), Timings* timings = nullptr, RigStats* stats = nullptr,
                   const std::string& source = "the volume", const RigMaker& make = {});

/// The rig of a mask, as every front end makes it: rig_field()'s rig.
SkeletonTree rig_from_mask(Mask mask, const ResolvedSkeleton& skeleton, const TreeOptions& tree, const RigOptions& rig,
                           Progress& progress = null_progress(), Timings* timings = nullptr, RigStats* stats = nullptr,
                           const std::string& source = "the volume");

/// The rig of a volume file (stages "read" .. "tree", then "rig"), bridged through the object, or
/// of a tree file (stages "read", "rig"; bridges interpolated between the tree's balls).
SkeletonTree rig_from_source(const VolumeSource& src, const SkeletonOptions& skeleton, const TreeOptions& tree,
                             const RigOptions& rig, Progress& progress = null_progress(), Timings* timings = nullptr,
                             RigStats* stats = nullptr);

/// The skeleton tree of a volume file (stage "tree" last), or, for a tree file, the tree it holds
/// (stage "read"; the skeleton and tree options are then not used).
SkeletonTree tree_from_source(const VolumeSource& src, const SkeletonOptions& skeleton, const TreeOptions& tree,
                              Progress& progress = null_progress(), Timings* timings = nullptr);

}  // namespace voxrig
