# Run by Blender: blender -b --factory-startup --python-exit-code 1 --python check_rigify.py -- ARGS
# A template rig as a Rigify metarig, end to end: import the figure with template='HUMANOID';
# Rigify's names and rig types on its bones; a walk BVH (Mixamo names) keyed onto the metarig
# by voxrig.load_animation (the shell test compares a frame with the CLI's); Rigify's own
# Generate Rig; then, with the generated rig active, its FK forearm control turned 70 degrees
# (the arm's IK_FK at 1): regrow() moves the forearm's voxels and nothing on the other arm.
# Prints one JSON line "RESULT {...}".
import argparse
import math
import os
import shutil
import sys

import bpy
import numpy as np
from mathutils import Quaternion

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import args, check, finish, install  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--zip", required=True)
ap.add_argument("--figure", required=True)
ap.add_argument("--walk", required=True)
ap.add_argument("--quadruped", help="a quadruped shape for template='QUADRUPED'")
ap.add_argument("--out", required=True)
a = args(ap)
out = {}
install(a.zip)
import voxrig_blender.live as live  # noqa: E402

scene = bpy.context.scene
scene.frame_start = 1

check(bpy.ops.voxrig.import_volume(filepath=a.figure, template="HUMANOID") == {"FINISHED"}, "import template=HUMANOID")
arm = bpy.context.view_layer.objects.active
st = live.state(arm)
vr = live.voxrig()
names = {b.name for b in arm.data.bones}
out["bones"] = sorted(names)
want = {"spine", "spine.001", "spine.002", "spine.003", "spine.004", "spine.006", "shoulder.L", "upper_arm.L",
        "forearm.L", "hand.L", "upper_arm.R", "forearm.R", "hand.R", "pelvis.L", "thigh.L", "shin.L", "foot.L",
        "toe.L", "heel.02.L", "thigh.R", "shin.R", "foot.R", "toe.R", "heel.02.R"}
check(want <= names, f"Rigify's bone names: missing {sorted(want - names)}")
check(not names & {"pelvis", "knee.L", "elbow.R", "root"}, "no joint names and no 'root' bone in the metarig")
types = {pb.name: pb.rigify_type for pb in arm.pose.bones if getattr(pb, "rigify_type", "")}
out["rigify_types"] = types
check(types.get("spine") == "spines.basic_spine" and types.get("spine.004") == "spines.super_head" and
      types.get("upper_arm.L") == "limbs.arm" and types.get("upper_arm.R") == "limbs.arm" and
      types.get("thigh.L") == "limbs.leg" and types.get("thigh.R") == "limbs.leg" and
      types.get("shoulder.L") == "basic.super_copy", f"Rigify's rig types: {types}")
check(arm.data.bones["forearm.L"].parent.name == "upper_arm.L" and arm.data.bones["forearm.L"].use_connect and
      arm.data.bones["thigh.L"].parent.name == "pelvis.L", "the chains hang as the rig's joints do")
vol = arm.voxrig.volume
out["rig_file"] = os.path.join(a.out, "rig.json")
shutil.copy(arm.voxrig.rig_file, out["rig_file"])
rest_count = arm.voxrig.rebuilt_voxels


def volume_mask():
    v = vr.read(bpy.path.abspath(vol.data.filepath))
    return np.asarray(v.array) > 0


rest = volume_mask()
check(rest.sum() == rest_count and rest_count > 0, "the rest volume")

# A Mixamo-named walk keyed onto the metarig: one key per frame, the volume follows.
check(bpy.ops.voxrig.load_animation(filepath=a.walk) == {"FINISHED"}, "load_animation(walk.bvh)")
out["frame_end"] = scene.frame_end
check(scene.frame_end > scene.frame_start + 10, f"the scene spans the clip: {scene.frame_start}..{scene.frame_end}")
scene.frame_set(10)
out["walk_vdb"] = os.path.join(a.out, "walk_0010.vdb")
shutil.copy(bpy.path.abspath(vol.data.filepath), out["walk_vdb"])
check(not np.array_equal(volume_mask(), rest), "frame 10 of the walk moved the volume")
arm.animation_data.action = None
for pb in arm.pose.bones:
    pb.rotation_quaternion = (1, 0, 0, 0)
    pb.location = (0, 0, 0)
scene.frame_set(1)
bpy.ops.voxrig.regrow()
check(np.array_equal(volume_mask(), rest), "back at rest with the clip taken off")

# Rigify's Generate Rig on the metarig.
bpy.ops.object.mode_set(mode="OBJECT")
bpy.context.view_layer.objects.active = arm
try:
    res = bpy.ops.pose.rigify_generate()
except RuntimeError as e:
    res = {str(e)}
check(res == {"FINISHED"}, f"Rigify's Generate Rig: {res}")
rig = getattr(arm.data, "rigify_target_rig", None)
check(rig is not None and live.pose_source(arm) is rig, "the generated rig drives the volume")
if rig is not None:
    out["generated_bones"] = len(rig.data.bones)
    pbs = rig.pose.bones
    check("forearm_fk.L" in pbs and "upper_arm_parent.L" in pbs and "IK_FK" in pbs["upper_arm_parent.L"],
          "the generated rig has the FK forearm and the IK/FK switch")
    bpy.ops.object.mode_set(mode="OBJECT")
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    rig.select_set(True)
    bpy.context.view_layer.objects.active = rig
    check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow() with the generated rig active")
    check(np.array_equal(volume_mask(), rest), "the generated rig at rest regrows the rest volume")
    pbs["upper_arm_parent.L"]["IK_FK"] = 1.0
    fk = pbs["forearm_fk.L"]
    fk.rotation_mode = "QUATERNION"
    fk.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(70))
    bpy.context.view_layer.update()
    check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow() after turning forearm_fk.L")
    posed = volume_mask()
    # Where the voxels changed, against the joints: the left forearm and hand, nothing on the right.
    joints = {j["name"]: np.asarray(j["world"]) for j in st.joints}
    g = vr.read(bpy.path.abspath(vol.data.filepath))
    zz, yy, xx = np.nonzero(posed != rest)
    sp, org = np.asarray(g.spacing), np.asarray(g.origin)
    world = np.stack([xx, yy, zz], axis=1) * sp + org
    # The body's left from the hips: this small figure's shoulders sit 8 voxels apart front to
    # back, and an axis through them leans towards the chest's front, where the turned forearm
    # swings.
    mid = 0.5 * (joints["shoulder.L"] + joints["shoulder.R"])
    side = joints["hip.L"] - joints["hip.R"]
    side /= np.linalg.norm(side)
    s = (world - mid) @ side
    half = float((joints["shoulder.L"] - mid) @ side)
    out["changed"] = int(len(s))
    out["changed_on_right"] = int(np.sum(s < 0))
    # The rest forearm (the elbow to the wrist, the elbow's ball left out): how much of it left.
    e, w = joints["elbow.L"], joints["wrist.L"]
    r = st.joints[[j["name"] for j in st.joints].index("elbow.L")]["radius_mm"]
    zz, yy, xx = np.nonzero(rest)
    pts = np.stack([xx, yy, zz], axis=1) * sp + org
    d = w - e
    t = (pts - e) @ d / (d @ d)
    near = np.linalg.norm(pts - e - np.outer(t, d), axis=1)
    fore = (t > 0) & (t < 1) & (np.linalg.norm(pts - e, axis=1) > 2 * r) & (near < 2 * r)
    idx = np.nonzero(rest)
    still = posed[idx[0][fore], idx[1][fore], idx[2][fore]]
    out["forearm_voxels"] = int(fore.sum())
    out["forearm_left_behind"] = float(still.mean()) if fore.any() else 1.0
    check(out["changed"] > 0 and out["changed_on_right"] == 0, f"nothing moved on the right: {out['changed_on_right']} voxels")
    check(np.all(s > half * 0.5), "every changed voxel lies out on the left arm")
    check(fore.sum() > 50 and out["forearm_left_behind"] <= 0.15,
          f"the forearm's voxels moved: {out['forearm_left_behind']:.2f} of {fore.sum()} left behind")
    out["pose"] = os.path.join(a.out, "fk_pose.json")
    check(bpy.ops.voxrig.export_pose(filepath=out["pose"]) == {"FINISHED"}, "export_pose() from the generated rig")
    out["fk_vdb"] = os.path.join(a.out, "fk.vdb")
    shutil.copy(bpy.path.abspath(vol.data.filepath), out["fk_vdb"])

# A quadruped as Rigify's wolf metarig: paws, a tail, and a control rig that drives the volume.
if a.quadruped:
    bpy.ops.object.mode_set(mode="OBJECT")
    try:
        res = bpy.ops.voxrig.import_volume(filepath=a.quadruped, template="QUADRUPED")
    except RuntimeError as e:
        res = {str(e)}
    check(res == {"FINISHED"}, f"import template=QUADRUPED: {res}")
    q = bpy.context.view_layer.objects.active if res == {"FINISHED"} else None
if a.quadruped and q is not None:
    qtypes = {pb.name: pb.rigify_type for pb in q.pose.bones if pb.rigify_type}
    out["quadruped_types"] = qtypes
    check(qtypes.get("spine.004") == "spines.basic_spine" and qtypes.get("spine.009") == "spines.super_head" and
          qtypes.get("front_thigh.L") == "limbs.front_paw" and qtypes.get("thigh.R") == "limbs.rear_paw" and
          qtypes.get("tail") == "spines.basic_tail", f"the wolf metarig's rig types: {qtypes}")
    qrest = q.voxrig.rebuilt_voxels
    try:
        res = bpy.ops.pose.rigify_generate()
    except RuntimeError as e:
        res = {str(e)}
    check(res == {"FINISHED"}, f"Generate Rig on the quadruped: {res}")
    qrig = getattr(q.data, "rigify_target_rig", None)
    check(qrig is not None and "front_shin_fk.L" in qrig.pose.bones, "the quadruped's control rig has FK paws")
    if qrig is not None:
        bpy.context.view_layer.objects.active = qrig
        # Rigify's paws (a 3-bone IK) and tail do not hold the metarig's rest exactly (its deform
        # bones lie up to ~3 degrees off): the volume follows the rig as it shows, so within 4 %.
        check(bpy.ops.voxrig.regrow() == {"FINISHED"} and abs(q.voxrig.rebuilt_voxels - qrest) <= 0.04 * qrest,
              f"the quadruped's control rig at rest regrows about the rest volume: {q.voxrig.rebuilt_voxels} vs {qrest}")
        qrest = q.voxrig.rebuilt_voxels
        qrig.pose.bones["upper_arm_parent.L" if "upper_arm_parent.L" in qrig.pose.bones else "front_thigh_parent.L"]["IK_FK"] = 1.0
        fk = qrig.pose.bones["front_shin_fk.L"]
        fk.rotation_mode = "QUATERNION"
        fk.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(60))
        bpy.context.view_layer.update()
        check(bpy.ops.voxrig.regrow() == {"FINISHED"} and q.voxrig.rebuilt_voxels != qrest,
              "turning the front shin's FK control moves the volume")

finish(out)
