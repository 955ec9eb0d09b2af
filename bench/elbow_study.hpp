#pragma once
// The blended-joints study (beyond the paper): a capsule bent 90 degrees at its middle, regrown
// with rigid balls and with blended joints, measured against the rest pose.
#include <cstddef>

namespace voxrig {

struct ShapeFigures {
  std::size_t volume = 0;         // object voxels
  std::size_t faces = 0;          // boundary faces (surface area)
  double roughness = 0;           // voxels a sigma-1.5 blur flips, per boundary face
};

struct ElbowStudy {
  ShapeFigures rest, rigid, blended;
  int nodes = 0;
};

/// Capsule from (16,32,32) to (80,32,32), radius 9, in a 96x64x64 grid; TP 2.0 skeleton; the
/// distal half turned by `angle` degrees about z at the node nearest the middle.
ElbowStudy elbow_study(double angle = 90.0, double thinness = 2.0, bool lossless = false);

}  // namespace voxrig
