#pragma once
// Physics on the skeleton: the armature's joints as point masses joined by rigid bones, under
// gravity, with springs that hold the limbs in their rest shape, integrated into an animation
// that `voxrig animate` regrows ([gagvani1998] §7 names physically based animation of the tree).
//
// Model. Every armature joint is a particle in world mm. Masses come from the regrown rest
// volume (voxels x voxel volume x density 1 g/cm^3), shared among the bones in proportion to
// the volume of their nodes' balls, each bone's share split between its two joints; no joint is
// lighter than a quarter of the mean (a joint with hardly any volume would stall the projection). Bones keep
// their rest length (a constraint). Stiffness is a zero-length spring on every bone's vector,
// U = k/2 |(x_tail - x_head) - (rest_tail - rest_head)|^2, which pulls the bone back to its rest
// direction with equal and opposite forces on its two joints (conservative, and stiff from the
// first degree of bending, unlike a distance spring across a straight joint); k is K times the
// two joints' reduced mass, so K is in
// 1/s^2 (sqrt(K) is the angular frequency of one spring). Damping pulls every velocity down at
// D 1/s. Pinned joints do not move: those named, or by default the trunk (the root and every
// joint whose radius is at least half the root's), so limbs hang from a body that stays put.
//
// Integrator (position-based dynamics [muller2007]): each frame is split into substeps h (at
// least 8, and more so that h sqrt(K) <= 0.25); a substep is a Verlet step
// x' = x + (1 - D h)(x - x_prev) + a h^2 with a = g + spring forces / m, then Gauss-Seidel
// projection of the bone lengths (24 sweeps, inverse-mass weighted). Verlet is symplectic and the
// projection only removes energy, so without damping the total energy (kinetic, gravitational,
// spring) does not grow; with D > 0 it decays. A system at rest without gravity stays exactly at
// rest (every force is zero).
//
// Collisions and limits (a tree that carries a rig, or any tree given a ground). The skeleton's
// balls are the collision shapes: each bone keeps up to six of its nodes' balls (the largest in
// each sixth of its length), carried at their place along the bone between its two joints.
// After the bone projection of every substep: a ground plane, normal against gravity, at
// `ground` mm along that normal (default: the rest object's lowest ball, so it stands on it)
// pushes balls out of it, and balls of bones that share no joint and do not touch at rest push
// each other apart; each correction is shared by the bone's two joints by inverse mass and the
// ball's place along the bone (position-based contacts [muller2007]). Then each bone whose
// joint has a cone limit is turned back into the cone about its rest direction as its parent
// bone has turned (twist is never invented, so it stays within range).
//
// Output. Per frame, each bone's world rotation is the smallest rotation taking its direction at
// rest, turned by its parent bone's rotation, onto its simulated direction, composed with the
// parent's (so twist is inherited, never invented); the animation stores the local rotations
// (parent^-1 * bone) per bone as quaternions, and the root's translation.
//
// Complexity: O(frames x substeps x (joints + springs)); memory O(joints x frames).
// Deviation: the paper names physics on the skeleton without a method; this one is ours.
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include "voxrig/core/progress.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/pose/armature.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

struct SimulateOptions {
  int frames = 48;                     // >= 1; frame 0 is the rest pose
  double fps = 24;                     // > 0
  Vec3 gravity = Vec3(0, 0, -9810);    // mm/s^2, world axes
  double stiffness = 10000;            // K, 1/s^2, >= 0
  double damping = 4;                  // D, 1/s, >= 0
  std::vector<std::string> pins;       // joint names or node ids; empty: the trunk (see above)
  std::optional<double> ground;        // mm along -gravity; default (rigs): the lowest rest ball
  bool collide = true;                 // rigs: ground and limb-limb contacts, cone limits
  int min_substeps = 8;
  void validate() const;               // throws InvalidArgument for non-finite or out-of-range values
};

struct Simulation {
  Armature armature;
  std::vector<double> mass;                 // g, per joint
  std::vector<bool> pinned;                 // per joint
  std::vector<std::vector<Vec3>> position;  // [frame][joint], world mm
  std::vector<double> energy;               // [frame] kinetic + gravitational + spring, g mm^2/s^2,
                                            // one substep before the frame, central velocities
  int substeps = 0;
  bool collisions = false;                  // contacts and limits were on
  double ground = 0;                        // the ground's height (mm along -gravity) when on
  std::size_t contacts = 0;                 // ball contacts resolved, all substeps
  double fps = 24;
  std::vector<std::vector<Eigen::Quaterniond>> local;  // [frame][joint]: the rotation of the bone ending at
                                                       // that joint, in its parent bone's frame (root: identity)
  std::vector<Vec3> root_translation;       // [frame], mm
};

/// Simulates the tree's armature. Throws InvalidArgument for bad options or unknown pins.
Simulation simulate(const SkeletonTree& tree, const SimulateOptions& opt = {}, Progress& progress = null_progress());

/// The animation as a "voxrig-animation" JSON document that read_animation reads.
nlohmann::json animation_to_json(const Simulation& sim);

}  // namespace voxrig
