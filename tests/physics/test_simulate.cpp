#include <gtest/gtest.h>

#include "voxrig/core/error.hpp"
#include "voxrig/generate/shapes.hpp"
#include "voxrig/model/model.hpp"
#include "voxrig/physics/simulate.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/skeleton/thinness.hpp"

using namespace voxrig;

namespace {

// A tapered zigzag rod along +x, thickest (the root) at the left end.
const SkeletonTree& rod() {
  static const SkeletonTree t = [] {
    ModelSkeleton m;
    m.grid.dims = {72, 40, 40};
    m.nodes = {{"0", Vec3(8, 20, 20), 5}, {"1", Vec3(22, 20, 20), 4}, {"2", Vec3(36, 25, 20), 3.5},
               {"3", Vec3(50, 20, 20), 3}, {"4", Vec3(64, 25, 20), 2.5}};
    m.edges = {{0, 1}, {1, 2}, {2, 3}, {3, 4}};
    return build_skeleton_tree(extract_skeleton(model_volume(m)));
  }();
  return t;
}

const SkeletonTree& insect_tree() {
  static const SkeletonTree t = build_skeleton_tree(extract_skeleton(generate_insect().mask));
  return t;
}

}  // namespace

TEST(Simulate, WithoutAForceEverythingStaysExactlyAtRest) {
  SimulateOptions o;
  o.frames = 30;
  o.gravity = Vec3::Zero();
  const Simulation s = simulate(insect_tree(), o);
  for (const auto& frame : s.position)
    for (std::size_t j = 0; j < frame.size(); ++j) ASSERT_EQ(frame[j], s.position[0][j]);
  for (const auto& frame : s.local)
    for (const auto& q : frame) ASSERT_EQ(q.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  for (double e : s.energy) EXPECT_EQ(e, 0.0);
}

TEST(Simulate, EnergyDoesNotGrowWithoutDampingAndDecaysWithIt) {
  SimulateOptions o;
  o.frames = 200;
  o.damping = 0;
  o.pins = {"root"};
  const Simulation s = simulate(rod(), o);
  const double e0 = s.energy.front();
  double lowest = e0;
  for (double e : s.energy) lowest = std::min(lowest, e);
  ASSERT_LT(lowest, e0 - 1);  // it moved: potential turned into motion
  for (std::size_t f = 0; f < s.energy.size(); ++f) EXPECT_LE(s.energy[f], e0 + 0.01 * (e0 - lowest)) << f;  // Verlet's O(h^2) wobble
  o.damping = 6;
  const Simulation d = simulate(rod(), o);
  EXPECT_LT(d.energy.back(), s.energy.back());
  // Damped: kinetic energy at the end is small (it settled).
  const auto& a = d.position[d.position.size() - 1];
  const auto& b = d.position[d.position.size() - 2];
  double speed = 0;
  for (std::size_t j = 0; j < a.size(); ++j) speed = std::max(speed, (a[j] - b[j]).norm() * o.fps);
  EXPECT_LT(speed, 5.0);  // mm/s
}

TEST(Simulate, APinnedLimpChainHangsStraightDown) {
  SimulateOptions o;
  o.frames = 480;
  o.stiffness = 0;
  o.damping = 3;
  o.pins = {"root"};
  const Simulation s = simulate(rod(), o);
  const auto& J = s.armature.joints;
  ASSERT_GE(J.size(), 3u);
  const Vec3 pin = s.position.back()[0];
  EXPECT_EQ(pin, s.position.front()[0]);
  double length = 0;
  for (std::size_t j = 1; j < J.size(); ++j)
    length = std::max(length, (s.position.front()[j] - s.position.front()[0]).norm());
  // The far end: below the pin by nearly the chain's length, and nearly under it.
  std::size_t far = 1;
  for (std::size_t j = 1; j < J.size(); ++j)
    if ((s.position.front()[j] - pin).norm() > (s.position.front()[far] - pin).norm()) far = j;
  const Vec3 end = s.position.back()[far];
  EXPECT_LT(end.z(), pin.z() - 0.9 * (s.position.front()[far] - pin).norm());
  EXPECT_LT(Vec3(end.x() - pin.x(), end.y() - pin.y(), 0).norm(), 0.2 * length);
  // Bones keep their length.
  for (std::size_t j = 1; j < J.size(); ++j) {
    const auto p = std::size_t(J[j].parent);
    EXPECT_NEAR((s.position.back()[j] - s.position.back()[p]).norm(), (s.position.front()[j] - s.position.front()[p]).norm(), 0.01);
  }
}

TEST(Simulate, TheAnimationFileReproducesTheSimulatedJoints) {
  SimulateOptions o;
  o.frames = 24;
  const Simulation s = simulate(insect_tree(), o);
  const Animation a = parse_animation(animation_to_json(s), "sim.json", ".");
  const Rig rig = make_rig(insect_tree(), a);
  const Clip clip = bake(a, rig);
  ASSERT_EQ(clip.frames(), o.frames);
  double worst = 0;
  for (int f = 0; f < clip.frames(); ++f) {
    const SkeletonTree t = frame_tree(rig, clip, f);
    for (std::size_t j = 0; j < s.armature.joints.size(); ++j) {
      const Vec3 p = t.grid.index_to_world(t.nodes[std::size_t(s.armature.joints[j].node)].position);
      worst = std::max(worst, (p - s.position[std::size_t(f)][j]).norm());
    }
  }
  EXPECT_LT(worst, 0.05);  // mm: the bones' lengths are held to this by the projection
  // Legs sag: some joint ends lower than it started, none of the pinned trunk moves.
  double drop = 0;
  for (std::size_t j = 0; j < s.armature.joints.size(); ++j) {
    if (s.pinned[j]) {
      EXPECT_EQ(s.position.back()[j], s.position.front()[j]);
    }
    drop = std::max(drop, s.position.front()[j].z() - s.position.back()[j].z());
  }
  EXPECT_GT(drop, 0.5);
}

TEST(Simulate, BadOptionsAreRefused) {
  SimulateOptions o;
  o.gravity = Vec3(0, std::nan(""), 0);
  EXPECT_THROW(simulate(rod(), o), InvalidArgument);
  o = {};
  o.stiffness = -1;
  EXPECT_THROW(simulate(rod(), o), InvalidArgument);
  o = {};
  o.damping = std::numeric_limits<double>::infinity();
  EXPECT_THROW(simulate(rod(), o), InvalidArgument);
  o = {};
  o.frames = 0;
  EXPECT_THROW(simulate(rod(), o), InvalidArgument);
  o = {};
  o.pins = {"knee_77"};
  EXPECT_THROW(simulate(rod(), o), InvalidArgument);
}
