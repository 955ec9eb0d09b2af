#pragma once
// Built-in synthetic volumes (`voxrig generate`), deterministic to the voxel.
//
//  - insect: 128^3, ~53.5k object voxels like the paper's: ellipsoid abdomen, thorax and head
//    along +x (head at +x), six two-segment legs (hip -> knee -> foot) spreading sideways (+-y)
//    and down (-z), two thin antennae. Left is +y.
//  - ellipsoid: 96x64x64, semi-axes 40, 24, 20 voxels, centred.
//  - trachea: 512x512x181, a tube of radius 11 about 115 slices long that splits into two
//    bronchi of radius 8 curving down and out, ~120k object voxels (the paper's MRI trachea:
//    512x512x181, 119,934 voxels).
//  - figure: a capsule figure with bent elbows and knees and segmentation noise (below).
//  - phantom: a 256^3 grey (float) volume for the renderer's mip and dvr modes.
// Shapes are unions of ellipsoids and capsules rasterised at voxel centres.
#include <cstdint>
#include <string>
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig {

/// The insect's legs, in index space, for rigging the demo.
struct InsectLeg {
  std::string name;  // "front_left", "middle_left", "hind_left", "front_right", ...
  Vec3 hip, knee, foot;
};

struct Insect {
  Mask mask;
  std::vector<InsectLeg> legs;
};

Insect generate_insect();

/// A figure of capsules with known joints, for rigging: 128x96x140, a torso (pelvis at the
/// bottom), neck and head along +z, arms bent 90 degrees at the elbows (forearms forward, -y),
/// legs bent at the knees, and seeded segmentation noise (two dozen small bumps on the surface,
/// a dozen dents into it), like a scan's mask. Left is +x.
struct FigureJoint {
  std::string name;  // elbow_left, hand_left, knee_right, foot_right, head, ...
  std::string kind;  // "bend" (elbows, knees) or "end" (hands, feet, the head's top)
  Vec3 position;     // index space (= world mm: unit spacing, zero origin)
  double radius;     // the limb's radius there, voxels
};
struct Figure {
  Mask mask;
  std::vector<FigureJoint> joints;
};
Figure generate_figure(std::uint32_t seed = 1);
/// A grey test volume (float32, values 0..1000, CT-like): a head-sized ellipsoid shell ("skull",
/// 1000), soft tissue inside (~300-400) with denser inclusions, smooth boundaries. n^3 voxels.
Grid<float> generate_phantom(int n = 256);
Mask generate_ellipsoid();
/// A dense label map (uint16, labels 1..cells, no background): `cells` seeds at seeded random
/// places in an n^3 grid, each voxel labelled with the seed whose 6-connected front reached it
/// first (a breadth-first flood from all seeds at once, ties to the earlier seed in raster order
/// of arrival): compact cells of about n^3 / cells voxels, like a dense segmentation. O(n^3).
/// Throws InvalidArgument unless 1 <= cells <= min(65535, n^3) and 1 <= n <= 2048.
Grid<std::uint16_t> generate_labels(int n = 128, int cells = 200, std::uint32_t seed = 1);
Mask generate_trachea();

/// The generator names `voxrig generate` accepts.
const std::vector<std::string>& generator_names();
/// Generates by name; throws InvalidArgument for an unknown name.
Mask generate(const std::string& name);

}  // namespace voxrig
