#pragma once
// The rig: the armature an animator would draw on a skeleton tree - a few joints at the limbs'
// forks, ends, elbows and narrowings - with the tree's nodes bound to its bones, motion limits
// per joint, and bridging balls so that the regrowth keeps the object's pieces in any pose.
//
// Computes, on a rest tree (docs/method.md, "The rig"):
//  1. Bridges. For every tree edge whose two strict balls leave a voxel of the segment between
//     their centres uncovered, a chain of bridging nodes along a 26-connected path through the
//     object (breadth-first, shortest), each an object voxel with the rest DT as radius, chosen
//     greedily so that consecutive balls cover the segment between them. Strict balls at object
//     voxels never leave the object, so bridges add no voxel outside it and the rig's Dice is at
//     least the tree's. An edge whose ends lie in different pieces of the object (26-connected)
//     is a cut: never bridged, never filled. Given a tree without its volume, a gap of at most
//     the larger radius is bridged by interpolated balls, a longer one is a cut.
//  2. Significance pruning. A leaf branch (the chain from an end node to the first node of
//     degree >= 3) has significance s = (max over its nodes p of |p - b| + r_p - r_b) / r_b: how
//     far its balls reach beyond the ball of the node b it leaves from, in radii of that ball
//     (at least 2 voxels: a digital skeleton's one-voxel twigs are no limbs);
//     lengths in mm, so s is scale-invariant and right on anisotropic grids. A limb reaches
//     several radii beyond the body it leaves; a bump of the surface a fraction of one. The least significant
//     branch below the threshold is pruned first (a heap; a branch that grows by a merge is
//     measured again), until every branch left is significant. Pruned nodes ride with the bone
//     they hang from.
//  3. Joints: the roots, the forks (degree >= 3) and ends of the pruned tree, and bends on the
//     chains between them: vertices Douglas-Peucker keeps at a tolerance of `bend` times the
//     chain's largest radius (at least 1.5 voxels) that turn by at least `bend_angle` degrees
//     over arms of 2 radii (at least 3 voxels), and narrowings where the mean radius over 1.5
//     radii ahead and behind differs by `narrowing` times or more. A bend closer than 2 of its
//     radii (at least 4 voxels) to another joint of its chain is dropped (the lower score first).
//  4. A bone budget (`bones`, 48 unless told): the least significant branches go until the
//     forks and ends fit, then the bends with the largest turn fill what is left. A limbed shape
//     (a figure, an insect) needs far fewer; a plate-like one (a skull's medial surface) has a
//     branch everywhere, and the budget keeps those that reach farthest.
//     Pieces of the object under 5 % of the largest's ball volume get no joints: specks ride
//     with the bone they hang from.
//  5. Names, readable and stable: "root", then per chain of bones from a fork or root to the next
//     fork or end, its world direction (LPS: left/right = +-x, back/front = +-y, up/down = +-z,
//     the one or two largest components) numbered along the chain, the end ".tip":
//     "down_left.1", "down_left.tip"; a repeated direction gets "_2", "_3" in node order.
//  6. Limits: a cone about each bone's rest direction, half-angle the rest angle to the parent
//     bone less the angle the parent's ball subtends from the joint (at least 5 degrees), so the
//     limb cannot turn into its parent's ball; twist +-90 degrees. Roots' children are free.
//
//  7. Templates (rig/template.hpp): with `templ` humanoid or quadruped the joints are instead the
//     template's, fitted to the pruned tree and named as animators name them (pelvis, knee.L,
//     ...); `automatic` fits both and keeps the better, and a shape that fits neither (an organ,
//     a skull, an insect) gets the rig above, with the reason in RigStats::template_note.
//
// Complexity: bridges O(edges x segment + path searches in the object's box around each gapped
// edge); pruning O(n log n) plus the merged chains' lengths; joints O(n). A lossless 200k-node
// tree rigs in well under a second (bench/bench_rig.cpp).
// Deviations: the paper leaves joint choice to the animator's tool; this is ours.
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "voxrig/core/grid.hpp"
#include "voxrig/core/progress.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

/// Which template the rig's joints follow: none (the geometric rig above), a humanoid, a
/// quadruped, or the better fit of the two (automatic, the default).
enum class RigTemplate { automatic, humanoid, quadruped, none };

RigTemplate parse_rig_template(const std::string& name);  // auto|humanoid|quadruped|none
std::string_view to_string(RigTemplate t);

struct RigOptions {
  double significance = 1.0;  // leaf branches below this are pruned (>= 0)
  int bones = 48;             // keep at most this many bones, the most significant (>= 1)
  double bend = 1.0;          // Douglas-Peucker tolerance, in the chain's largest radius (> 0)
  double bend_angle = 25;     // degrees a bend turns at least, [0, 180)
  double narrowing = 2.0;     // radius ratio that makes a joint (> 1)
  bool blend = true;          // poses blend the bone transforms near joints
  RigTemplate templ = RigTemplate::automatic;
  /// The world is the patient's LPS frame (a DICOM series, a NIfTI file): a template's .L side is
  /// the one at +x, the patient's left. Otherwise the sides come from the fit (up x front).
  bool patient_frame = false;
  /// A humanoid rig's fingers too (--detail hands), where the hands show them: each finger a
  /// branch of the tree below the wrist, named thumb, index, middle, ring, pinky (thumb.L.1,
  /// thumb.L.2, thumb.L.3, thumb.L.tip, ...), on top of the bone budget, which stays the body's.
  bool hands = false;
  /// A rig made from a volume first fills the object's enclosed cavities of at most this many
  /// voxels (filter.hpp, fill_cavities): noise holes of a thresholded scan, each of which would
  /// shrink the DT around it and grow skeleton sheets that read as limbs. 0 keeps every cavity.
  int fill_cavities = 8;
  /// A rig made from a volume whose surface is noisy (voxel-scale speckle, as a thresholded
  /// scan's) may be made from the object's 3x3x3 majority vote (filter.hpp, majority_filter):
  /// each speck is a skeletal voxel of its own, and the skeleton's crust of one-voxel balls
  /// along the surface reads as limbs, so that no template fits. `automatic` votes where the
  /// skeleton says the surface is noisy or rough (surface_noise() in pipeline/skeletonize.hpp)
  /// and keeps the vote's rig where it is better (rig_field() there says how); `on` always
  /// rigs the vote, `off` never.
  enum class Denoise { automatic, on, off } denoise = Denoise::automatic;
  void validate() const;      // throws InvalidArgument
};

RigOptions::Denoise parse_denoise(const std::string& name);  // auto|on|off
std::string_view to_string(RigOptions::Denoise d);

/// The object a rig bridges through: its mask (on the tree's grid) and the rest DT at an
/// object voxel, in the tree's metric unit.
struct RestObject {
  const Mask* mask = nullptr;
  std::function<double(const Index3&)> radius;
};

/// What build_rig() did, for summaries.
struct RigStats {
  std::size_t joints = 0, bones = 0, bridges = 0, cuts = 0, pruned_branches = 0;
  std::string templ = "none";   // the template the joints follow: humanoid, quadruped or none
  std::string template_note;    // why no template was used (automatic), empty otherwise
  double fit_cost = 0;          // the fit's cost (lower is better; 0 without a template)
  Vec3 up = Vec3::Zero(), front = Vec3::Zero(), left = Vec3::Zero();  // world
  std::string frame_source = "fit";  // "fit" (up x front), or "lps" (left = +x, patient_frame)
  std::size_t cavities_filled = 0;   // voxels of enclosed cavities filled first (rig_from_mask)
  bool denoised = false;             // the object's majority vote was rigged (RigOptions::denoise)
  int votes = 0;                     // how many votes in a row (up to 3: speckle of two voxels takes two)
  std::size_t skeletal_voxels = 0;   // the skeleton the rigged tree was built from (rig_field())
  double one_voxel_share = 0;        // the measure of noise: skeletal voxels whose ball is one voxel,
  double one_voxel_per_100_faces = 0;  // per skeletal voxel and per 100 faces of the surface
};

/// The rigged tree: the input's nodes plus bridges, renumbered breadth-first (parents first),
/// with `rig` set. The input must be at rest (positions on their voxels); a tree that already
/// carries a rig is rigged again from its nodes. `object` may be null (a tree file alone).
/// Throws InvalidArgument for bad options, InvalidData for a posed tree.
SkeletonTree build_rig(const SkeletonTree& tree, const RigOptions& opt = {}, const RestObject* object = nullptr,
                       Progress& progress = null_progress(), RigStats* stats = nullptr);

}  // namespace voxrig
