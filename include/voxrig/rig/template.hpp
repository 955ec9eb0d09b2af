#pragma once
// Template rigs: the joints of a humanoid or a quadruped, named as animators name them, fitted
// to a rest tree's skeleton (docs/rig.md).
//
// Computes, on the rig's bridged tree (rig/rig.hpp steps 1-2), in world mm:
//  1. Prominent ends. The body is the largest piece. Its leaf branches are pruned by their reach
//     beyond the ball they leave from, R = max over the branch's nodes p of |p - b| + r_p - r_b
//     (mm, absolute), least first (a heap; a branch that grows by a merge is measured again),
//     until K ends are left: K = 5 for a humanoid (head, arms, legs), 6 or 5 for a quadruped
//     (head, four legs, a tail or none). A bump of a noisy surface reaches a voxel or two, a
//     finger centimetres, a limb most of the body, so the K ends are the extremities whatever
//     the surface. A shape whose strongest pruned end reaches over half its weakest kept one has
//     more limbs than the template (an insect's six legs) and does not fit; an end pruned from
//     the outer half of a kept end's chain (a thumb, a heel) is part of that limb and does not
//     count.
//  2. Assignment. Every assignment of the K ends to the chains (head, tail, two pairs of limbs)
//     is scored: the pelvis P is where the paths between the hind (or lower) limbs and the head
//     meet, the chest C where the front (upper) limbs' paths meet the head's. A humanoid's legs
//     leave P opposite the spine P->C, its arms leave the axis' upper part, its head goes on up;
//     a quadruped's four legs point one way, across the spine, the head beyond C and the tail
//     behind P. Pairs match in length, legs are no thinner than arms. The cheapest assignment
//     that breaks no rule wins; `automatic` takes the cheaper template, and a shape that fits
//     neither keeps the geometric rig with the reason.
//  3. Frame. Up: the pelvis towards the head (humanoid), against the legs (quadruped); front:
//     where the feet point (humanoid), towards the chest (quadruped); the character's left is
//     up x front. ".L" joints are on that side.
//  4. Joints. The tree is re-rooted at the pelvis and every chain is the tree path from its
//     parent joint to its end (a path that first runs along another chain is re-hung from the
//     parent joint). On each chain the joints sit where the shape shows them - a bend (a bent
//     elbow, a knee, the ankle where the foot turns forward), a narrowing (the neck), the place
//     a limb leaves the trunk (radius down to the limb's) - and elsewhere at the proportions of
//     Rigify's human and wolf metarigs along the chain's arc length. Hips are spliced in on the
//     thigh's axis at the pelvis' height, tips at the last object voxel beyond each end: new
//     nodes at object voxels with the rest DT as radius, so they add no voxel outside the object.
//  5. Fingers (RigOptions::hands, a humanoid's): the branches of the tree below each wrist that
//     reach at least 0.3 of the farthest fingertip's distance from it, up to five, named by the
//     thumb (the tip nearest the wrist) and across the hand from it; joints at the metarig's
//     knuckle and phalanx proportions (docs/rig.md, "Fingers").
//
// Complexity: the pruning O(n log n) plus merged chains' lengths; the assignment O(K! x depth).
// Deviations: a geometric fit, not Pinocchio's discrete embedding; joints sit on the skeleton
// (or on spliced object voxels), not on the mesh's bone positions.
#include <string>
#include <string_view>
#include <vector>

#include "voxrig/rig/rig.hpp"

namespace voxrig {

/// The joint names of a template: the body's major joints (humanoid: 25; quadruped: 22) and then
/// the limbs' tips, which end the hand and the paw bones (hand.L.tip, front_toe.L.tip, toe.L.tip;
/// a tip is left out where the limb ends at its last joint). A quadruped's tail joints "tail",
/// "tail.1", ... "tail.tip" come on top where the shape has a tail. Empty for none/automatic.
const std::vector<std::string>& template_joint_names(RigTemplate t);

}  // namespace voxrig
