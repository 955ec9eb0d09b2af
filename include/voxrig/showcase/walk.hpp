#pragma once
// A walk cycle as a motion-capture clip: a Mixamo-named skeleton (mixamorig:Hips, ...:LeftUpLeg,
// ...) in BVH, the way character libraries ship clips, made here so that the demo and the tests
// retarget a clip whose skeleton is not the rig's.
//
// The skeleton: a 1.8 m figure in T-pose, in centimetres, Y up, facing +Z, its left at +X
// (BVH's usual frame), with a hand and a head top end site and two finger joints that map to
// nothing. The motion, per cycle of `cycle` seconds: legs swinging +-25 degrees at the hips with
// the knee bending up to 45 degrees in the swing, the arms lowered 70 degrees from the T-pose
// and swinging +-20 degrees against the legs, the elbows bent 15 degrees, the hips bobbing 2 cm
// twice a cycle and moving forward at `speed`. Deterministic text; O(frames x joints).
#include <filesystem>

namespace voxrig {

struct WalkOptions {
  int frames = 48;       // >= 1
  double fps = 24;       // > 0
  double cycle = 1.0;    // seconds per stride pair, > 0
  double speed = 0;      // forward root motion, cm/s (0: in place, as the volume's grid stays put)
  void validate() const; // throws InvalidArgument
};

void write_walk_bvh(const std::filesystem::path& path, const WalkOptions& opt = {});

}  // namespace voxrig
