#pragma once
// A neurite-like label map for tests and benchmarks, like a dense connectomics cutout: cells of
// branching tubes of varying radius that touch each other, with thin spines, a few somata and
// cut ends at the faces of the box.
//
// What it computes, all from one seeded generator (the same seed gives the same voxels):
//  - `cells` cells. A cell has a soma (a ball, radius 12 to 24 voxels, at most n/8) in a box 10 % larger than the
//    grid, so that some somata lie outside it and only their neurites enter, or none (60 % of
//    cells: a piece of axon or dendrite passing through, started on a face of the box).
//  - Each soma sends 2 to 4 neurites; a passing cell is one. A neurite is a chain of capsules
//    (segments 3 to 5 radii long) whose direction persists and wanders (a random walk of the
//    tangent), whose radius starts at 1.5 to 9 voxels (at most n/16) and tapers by 3 % a segment to at
//    least 1.2 voxels, and which branches with probability 0.12 a segment (the child at 0.75 of
//    the radius, 30 to 70 degrees off). It ends where it leaves the grid (a cut end at a face) or
//    after 60 segments.
//  - Spines: with probability 0.3 a segment sprouts a spine of radius 1 voxel, 3 to 7 voxels
//    long, across the neurite, ending in a head of radius 1.5 to 2.
//  - Rasterised at voxel centres. Where two cells' tubes overlap, a voxel goes to the tube it lies
//    deeper in (the smaller distance to the axis over the radius; ties to the earlier cell), so
//    neighbours touch along a shared wall instead of one swallowing the other.
// Labels are 1..cells in the order the cells are made; a cell that ends up with no voxel (a soma
// outside the grid whose neurites all leave at once) leaves its label unused. Background is 0.
//
// Complexity: O(sum of the capsules' box volumes), in parallel over slabs of z.
#include <cstdint>

#include "voxrig/core/grid.hpp"

namespace voxrig {

struct NeuriteOptions {
  int size = 128;          // voxels a side, [8, 2048]
  int cells = 158;         // [1, 2^24]; a 512^3 EM cutout holds about 2,500, so n^2 / 104
  std::uint32_t seed = 1;
  void validate() const;   // throws InvalidArgument
};

/// The label map (uint32, unit spacing, zero origin).
Grid<std::uint32_t> generate_neurites(const NeuriteOptions& opt = {});

}  // namespace voxrig
