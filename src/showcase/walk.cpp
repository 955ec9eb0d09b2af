#include "voxrig/showcase/walk.hpp"

#include <array>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"

namespace voxrig {

void WalkOptions::validate() const {
  if (frames < 1 || frames > 100000) throw InvalidArgument("a walk has 1 to 100000 frames");
  if (!(fps > 0) || !std::isfinite(fps)) throw InvalidArgument("the walk's frame rate must be > 0");
  if (!(cycle > 0) || !std::isfinite(cycle)) throw InvalidArgument("the walk's cycle must be > 0 seconds");
  if (!std::isfinite(speed)) throw InvalidArgument("the walk's speed must be finite");
}

namespace {

struct WalkJoint {
  const char* name;
  int parent;
  double ox, oy, oz;          // offset, cm
  double ex = 0, ey = 0, ez = 0;  // end site offset (all zero: none)
};

// The skeleton, parents first (the BVH's depth-first order is built from it).
const std::vector<WalkJoint>& skeleton() {
  static const std::vector<WalkJoint> j = {
      {"Hips", -1, 0, 100, 0},
      {"Spine", 0, 0, 10, 0},
      {"Spine1", 1, 0, 12, 0},
      {"Spine2", 2, 0, 13, 0},
      {"Neck", 3, 0, 17, 0},
      {"Head", 4, 0, 10, 0, 0, 18, 0},
      {"LeftShoulder", 3, 6, 12, 0},
      {"LeftArm", 6, 12, 0, 0},
      {"LeftForeArm", 7, 27, 0, 0},
      {"LeftHand", 8, 25, 0, 0},
      {"LeftHandIndex1", 9, 10, 0, 2, 6, 0, 0},
      {"RightShoulder", 3, -6, 12, 0},
      {"RightArm", 11, -12, 0, 0},
      {"RightForeArm", 12, -27, 0, 0},
      {"RightHand", 13, -25, 0, 0},
      {"RightHandIndex1", 14, -10, 0, 2, -6, 0, 0},
      {"LeftUpLeg", 0, 9, -6, 0},
      {"LeftLeg", 16, 0, -44, 0},
      {"LeftFoot", 17, 0, -42, 0},
      {"LeftToeBase", 18, 0, -7, 12, 0, 0, 8},
      {"RightUpLeg", 0, -9, -6, 0},
      {"RightLeg", 20, 0, -44, 0},
      {"RightFoot", 21, 0, -42, 0},
      {"RightToeBase", 22, 0, -7, 12, 0, 0, 8},
  };
  return j;
}

}  // namespace

void write_walk_bvh(const std::filesystem::path& path, const WalkOptions& opt) {
  opt.validate();
  const auto& sk = skeleton();
  const std::size_t n = sk.size();
  std::vector<std::vector<int>> kids(n);
  for (std::size_t i = 1; i < n; ++i) kids[std::size_t(sk[i].parent)].push_back(int(i));
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(4);
  o << "HIERARCHY\n";
  std::vector<int> order;
  auto emit = [&](auto&& self, int j, int depth) -> void {
    const std::string ind(std::size_t(depth) * 2, ' ');
    const WalkJoint& w = sk[std::size_t(j)];
    o << ind << (j == 0 ? "ROOT " : "JOINT ") << "mixamorig:" << w.name << "\n" << ind << "{\n";
    o << ind << "  OFFSET " << w.ox << " " << w.oy << " " << w.oz << "\n";
    o << ind << "  CHANNELS " << (j == 0 ? "6 Xposition Yposition Zposition " : "3 ") << "Zrotation Xrotation Yrotation\n";
    order.push_back(j);
    for (int c : kids[std::size_t(j)]) self(self, c, depth + 1);
    if (w.ex != 0 || w.ey != 0 || w.ez != 0)
      o << ind << "  End Site\n" << ind << "  {\n" << ind << "    OFFSET " << w.ex << " " << w.ey << " " << w.ez << "\n"
        << ind << "  }\n";
    o << ind << "}\n";
  };
  emit(emit, 0, 0);
  o << "MOTION\nFrames: " << opt.frames << "\nFrame Time: " << std::setprecision(8) << 1.0 / opt.fps << "\n";
  o.precision(4);
  const double pi = std::numbers::pi;
  for (int f = 0; f < opt.frames; ++f) {
    const double t = f / opt.fps, ph = 2 * pi * t / opt.cycle, s = std::sin(ph);
    // Per joint: Z, X, Y rotation (degrees).
    std::vector<std::array<double, 3>> rot(n, {0, 0, 0});
    auto set = [&](const char* name, double z, double x, double y) {
      for (std::size_t i = 0; i < n; ++i)
        if (std::string(sk[i].name) == name) rot[i] = {z, x, y};
    };
    // Legs: forward is a negative X turn; the knee bends (positive X) in the swing.
    const double swing_l = -25 * s, swing_r = 25 * s;
    const double knee_l = 5 + 40 * std::max(0.0, std::sin(ph + 0.6)), knee_r = 5 + 40 * std::max(0.0, -std::sin(ph + 0.6));
    set("LeftUpLeg", 0, swing_l, 0);
    set("RightUpLeg", 0, swing_r, 0);
    set("LeftLeg", 0, knee_l, 0);
    set("RightLeg", 0, knee_r, 0);
    set("LeftFoot", 0, -0.3 * knee_l, 0);
    set("RightFoot", 0, -0.3 * knee_r, 0);
    // Arms down from the T-pose, swinging against the legs; elbows a little bent.
    set("LeftArm", -70, 0, 20 * s);
    set("RightArm", 70, 0, 20 * s);
    set("LeftForeArm", 0, 0, -15);
    set("RightForeArm", 0, 0, 15);
    set("Spine1", 0, 0, -4 * s);
    set("Hips", 0, 0, 4 * s);
    const double x = 0, y = 100 + 2 * std::cos(2 * ph), z = opt.speed * t;
    bool first = true;
    for (int j : order) {
      if (j == 0) {
        o << x << " " << y << " " << z;
        first = false;
      }
      const auto& r = rot[std::size_t(j)];
      o << (first ? "" : " ") << r[0] << " " << r[1] << " " << r[2];
      first = false;
    }
    o << "\n";
  }
  write_text_file(path, o.str());
}

}  // namespace voxrig
