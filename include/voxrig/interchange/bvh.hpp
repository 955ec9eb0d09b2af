#pragma once
// The armature and its animation in BVH, the motion-capture text format animation tools read
// (Blender, MotionBuilder, Maya); glTF 2.0 is interchange/gltf.hpp, which shares these conventions.
//
// Axes and units (choice): voxrig's world is right-handed, +z up, in mm. BVH files are Y-up in
// mm: (x, y, z) -> (x, z, -y), one BVH unit per mm (Blender imports them at scale 1: one
// Blender unit per mm). glTF is Y-up in metres (the glTF convention): the same axis change and
// mm / 1000.
//
// Structure: one BVH joint / glTF node per bone, placed at the bone's head and named after the
// bone (its tail joint: "end_40"), under a root "root" at the root node; a bone's rotation turns
// its chain and everything below it. BVH channels: root Xposition Yposition Zposition
// Zrotation Xrotation Yrotation, other joints Zrotation Xrotation Yrotation (R = Rz Rx Ry), degrees
// with 10 decimals, every frame. glTF: a skin over the joint nodes with inverse bind matrices, a
// small proxy mesh (one triangle per bone, weight 1 to its bone) so importers keep the skin, and
// one animation with a rotation channel per joint (+ root translation), LINEAR (STEP for step
// interpolation), one key per frame.
//
// What travels: bone rotations and root translation. Radius edits (bulge, pinch, ripple) and
// new limbs are voxrig's own and stay in its animation files.
//
// Import reads files written here or by tools that keep the joint names (Blender re-exports do):
// the names name the tree nodes, so the armature is rebuilt exactly and checked against the tree
// (a different armature is an error). A rig's files name its bones as bone_names() does (Rigify's
// segment names for a template rig); glTF reads those back exactly, BVH through the Rigify map. BVH: channels in any order, position channels on non-root
// joints must equal their offsets. glTF: any rest orientation (Blender's bone rolls); each frame's
// bone transform is node-global x inverse bind, so rest-pose conventions cancel. Rotations
// round-trip to 1e-9 degree (BVH text) and float precision (glTF, ~1e-7): regrown frames of a
// re-imported animation match voxel for voxel except, rarely, a voxel on a ball's exact boundary.
#include <filesystem>

#include "voxrig/interchange/retarget.hpp"
#include "voxrig/pose/animation.hpp"
#include "voxrig/rig/rig.hpp"

namespace voxrig {

/// How exported bones are named: Rigify's segment names for a template rig (the default), or
/// Mixamo's joint names (`voxrig export --names mixamo`).
enum class BoneNaming { rigify, mixamo };

namespace interchange {
/// The template a rig's joints follow, told from their names (humanoid, quadruped, or none).
RigTemplate template_of(const Armature& arm);

/// The name each bone of a rig goes by in BVH, in Blender and in the editor, one per armature
/// joint (the bone that ends at it; the root's is the whole body's). A template rig's bones follow
/// Rigify's convention, named for the segment they span, after its human and wolf metarigs
/// ("forearm.L" from the elbow to the wrist, "hand.L" from the wrist to the hand's tip, "shin.L"
/// from the knee to the ankle, "root" for the whole body); any other rig's bones go by their tail
/// joint, as the armature names them. With mixamo, a humanoid template rig's bones are named
/// after the Mixamo joint at their head ("mixamorig:LeftForeArm" for the bone from the elbow to
/// the wrist, "mixamorig:Hips" for the root); the bones Mixamo's skeleton lacks (the pelvis to a
/// hip, the chest to a clavicle, the pelvis to the spine) get "mixamorig:" names of their own
/// (LeftHipRoot, LeftShoulderRoot, HipsSpine). InvalidArgument for mixamo on a rig that is no
/// humanoid template rig.
std::vector<std::string> bone_names(const Armature& arm, BoneNaming naming = BoneNaming::rigify);
}  // namespace interchange

void write_bvh(const std::filesystem::path& path, const Rig& rig, const Clip& clip, BoneNaming naming = BoneNaming::rigify);

/// Reads a BVH file written here or by a tool that kept the joint names, onto `rest`.
ImportedClip read_bvh(const std::filesystem::path& path, const SkeletonTree& rest);

/// Reads any BVH file as a source clip for retargeting (interchange/retarget.hpp): its joints,
/// rest positions and per-frame world rotations, whatever its names and proportions.
SourceClip read_bvh_clip(const std::filesystem::path& path);

}  // namespace voxrig
