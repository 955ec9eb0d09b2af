#pragma once
// Douglas-Peucker simplification of a polyline [douglas1973]: the vertices a simplification to
// within `tolerance` keeps (the two ends always). A vertex is kept when it lies farther than the
// tolerance from the chord of the part it splits, recursively. O(n log n) typical, O(n^2) worst.
// Used for the armature's bend joints and the rig's bends.
#include <vector>

#include "voxrig/core/grid.hpp"

namespace voxrig {

/// Per vertex: 1 when kept. Empty for an empty polyline.
std::vector<char> douglas_peucker(const std::vector<Vec3>& points, double tolerance);

}  // namespace voxrig
