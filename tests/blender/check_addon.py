# Run by Blender: blender -b --factory-startup --python-exit-code 1 --python check_addon.py -- ARGS
# Installs voxrig_blender from its zip the way a user does and drives it through its operators:
# import a scan, turn a bone (live regrowth), key a bone (frame handler), an IK constraint,
# regrow(), export_pose(), bake() and Blender's own VDB-sequence import of the bake, a Cycles
# render, and the bad inputs (a missing file, a renamed bone, an unwritable bake folder). Prints
# one JSON line "RESULT {...}"; the shell test compares the files with the CLI's.
import argparse
import math
import os
import shutil
import sys

import bpy
from mathutils import Quaternion, Vector

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from checks import args, check, expect_error, finish, install, render_settings  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--zip", required=True)
ap.add_argument("--scan", required=True)
ap.add_argument("--grey", help="a grey scan and its threshold: PATH:THRESHOLD")
ap.add_argument("--figure", help="a humanoid shape for template=")
ap.add_argument("--out", required=True)
a = args(ap)
out = {}

# Install and enable from the zip, as a user does (HOME is a scratch folder: a fresh profile).
install(a.zip)
import addon_utils  # noqa: E402

check(addon_utils.check("voxrig_blender")[1], "add-on enabled")

scene = bpy.context.scene
scene.frame_start, scene.frame_end = 1, 5

# Bad input first: the add-on reports and Blender keeps working.
out["missing_file"] = expect_error(lambda: bpy.ops.voxrig.import_volume(filepath=os.path.join(a.out, "nope.nrrd")),
                                   ["voxrig:", "does not exist"])
not_a_scan = os.path.join(a.out, "not_a_scan.nrrd")
with open(not_a_scan, "w") as f:
    f.write("this is not NRRD\n")
out["unreadable_file"] = expect_error(lambda: bpy.ops.voxrig.import_volume(filepath=not_a_scan), ["voxrig:", "not_a_scan"])
check(not [o for o in scene.objects], "nothing created by a failed import")

# Import.
check(bpy.ops.voxrig.import_volume(filepath=a.scan) == {"FINISHED"}, "import_volume")
arm = [o for o in scene.objects if o.type == "ARMATURE"][0]
vol = arm.voxrig.volume
import voxrig_blender.live as live  # noqa: E402
import voxrig  # noqa: E402  (the module the add-on found)

st = live.state(arm)
out["bones"] = [b.name for b in arm.data.bones]
out["joints"] = [j["name"] for j in st.joints]
out["bone_tails"] = {b.name: list(arm.matrix_world @ b.tail_local) for b in arm.data.bones}
out["rig_file"] = os.path.join(a.out, "rig.json")  # Blender removes its session folder when it quits
shutil.copy(arm.voxrig.rig_file, out["rig_file"])
out["rest_vdb"] = os.path.join(a.out, "rest.vdb")
shutil.copy(bpy.path.abspath(vol.data.filepath), out["rest_vdb"])
vol.data.grids.load()
out["rest_grids"] = [g.name for g in vol.data.grids]
out["object_voxels"] = arm.voxrig.object_voxels
out["rest_rebuilt"] = arm.voxrig.rebuilt_voxels
check(vol.parent == arm, "the volume rides with the armature")

# Turn a bone by hand: the depsgraph handler regrows (at once in background mode).
kids = [j for j in st.joints if j["parent"] == "root"]
bone = max(kids, key=lambda j: sum(1 for k in st.joints if k["parent"] == j["name"]))["name"]
out["bone"] = bone
before = vol.data.filepath
pb = arm.pose.bones[bone]
pb.rotation_quaternion = Quaternion((1.0, 0.3, 0.2), math.radians(40))
bpy.context.view_layer.update()
check(vol.data.filepath != before, "a pose change regrew the volume (depsgraph handler)")
out["live_voxels"] = arm.voxrig.rebuilt_voxels
check(not os.path.exists(bpy.path.abspath(before)), "the previous live file is removed")

# The pose voxrig reads is the pose Blender shows: every joint of the posed tree lies at its
# bone's posed tail (the root at its head), within float32's reach. A rig blends nodes within one
# ball radius of a bone's head (a curve instead of a kink), so joints that close to their parent
# are left out.
by_name = {j["name"]: j for j in st.joints}
rigid = [j for j in st.joints if j["parent"] is None or
         (Vector(j["world"]) - Vector(by_name[j["parent"]]["world"])).length >= by_name[j["parent"]]["radius_mm"]]
check(len(rigid) > len(st.joints) // 2, f"most joints lie outside the blend zones ({len(rigid)} of {len(st.joints)})")


def pose_error(pose):
    posed = st.tree.pose(pose)
    nodes = posed.nodes
    worst = 0.0
    for j in rigid:
        p = arm.pose.bones[j["name"]]
        blender = arm.matrix_world @ (p.head if j["parent"] is None else p.tail)
        ours = Vector(nodes["world"][j["node"]].tolist())
        worst = max(worst, (blender - ours).length)
    return worst


out["pose_error_mm"] = pose_error(live.current_pose(arm))
check(out["pose_error_mm"] < 1e-3, f"posed joints at the bones' tails ({out['pose_error_mm']} mm)")

# regrow() and export_pose(): the files the shell test gives to the CLI.
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow()")
out["regrow_vdb"] = os.path.join(a.out, "regrow.vdb")
shutil.copy(bpy.path.abspath(vol.data.filepath), out["regrow_vdb"])
out["pose_json"] = os.path.join(a.out, "pose.json")
check(bpy.ops.voxrig.export_pose(filepath=out["pose_json"]) == {"FINISHED"}, "export_pose()")

# IK: a constraint moves the bones, and the regrown volume follows it.
ends = [j for j in st.joints if not any(k["parent"] == j["name"] for k in st.joints)]
end = [j for j in ends if j["parent"] != "root" and by_name[j["parent"]]["parent"] is not None][0]["name"]
target = bpy.data.objects.new("ik_target", None)
scene.collection.objects.link(target)
tail = arm.matrix_world @ arm.pose.bones[end].tail
target.location = tail + Vector((0.0, 0.0, 12.0))
ik = arm.pose.bones[end].constraints.new("IK")
ik.target = target
ik.chain_count = 2
bpy.context.view_layer.update()
out["ik_pose_error_mm"] = pose_error(live.current_pose(arm, bpy.context.evaluated_depsgraph_get()))
check(out["ik_pose_error_mm"] < 1e-3, f"IK pose read exactly ({out['ik_pose_error_mm']} mm)")
ik_pose = live.current_pose(arm, bpy.context.evaluated_depsgraph_get())
check(any(r.get("child") == end for r in ik_pose["rotations"]), "IK turned the end bone")
arm.pose.bones[end].constraints.remove(ik)
bpy.data.objects.remove(target)

# Keyframes: frame 1 at rest, frame 5 turned; the frame handler regrows on frame change.
pb.rotation_quaternion = Quaternion((1, 0, 0, 0))
pb.keyframe_insert("rotation_quaternion", frame=1)
pb.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(-50))
pb.keyframe_insert("rotation_quaternion", frame=5)
scene.frame_set(1)
rest_path = vol.data.filepath
check(arm.voxrig.rebuilt_voxels == out["rest_rebuilt"], "frame 1 (rest) regrows the rest volume")
scene.frame_set(3)
check(vol.data.filepath != rest_path, "a frame change regrew the volume (frame handler)")
out["frame3_voxels"] = arm.voxrig.rebuilt_voxels

# Bake, and Blender's own VDB-sequence import of it.
bake_dir = os.path.join(a.out, "bake")
os.makedirs(os.path.join(bake_dir, ".voxrig-bake-999999999-x"))  # a killed Blender's staging: removed
check(bpy.ops.voxrig.bake(directory=bake_dir) == {"FINISHED"}, "bake()")
files = sorted(os.listdir(bake_dir))
out["bake_files"] = files
check(files == [f"frame_{i:04d}.vdb" for i in range(1, 6)], f"5 frames, no staging left: {files}")
bpy.ops.object.volume_import(filepath=os.path.join(bake_dir, files[0]), directory=bake_dir,
                             files=[{"name": f} for f in files], use_sequence_detection=True)
seq = [o for o in scene.objects if o.type == "VOLUME" and o != vol][0]
check(seq.data.is_sequence and seq.data.frame_duration == 5, "Blender imports the bake as a 5-frame sequence")
seq.data.grids.load()
out["bake_grids"] = [g.name for g in seq.data.grids]

# An unwritable bake folder: a clear report, nothing written, Blender goes on.
blocker = os.path.join(a.out, "a_file")
open(blocker, "w").close()
out["bake_unwritable"] = expect_error(lambda: bpy.ops.voxrig.bake(directory=os.path.join(blocker, "bake")),
                                      ["voxrig:", "cannot bake into"])

# A renamed bone: regrow and export report it; renamed back, all works again.
arm.data.bones[bone].name = bone + "_renamed"
out["renamed_bone"] = expect_error(lambda: bpy.ops.voxrig.regrow(), ["voxrig:", bone, "renamed or deleted"])
expect_error(lambda: bpy.ops.voxrig.export_pose(filepath=os.path.join(a.out, "bad_pose.json")), ["renamed or deleted"])
check(not os.path.exists(os.path.join(a.out, "bad_pose.json")), "no pose file written for a renamed bone")
arm.data.bones[bone + "_renamed"].name = bone
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow() after the bone got its name back")

# A bone moved in Edit mode: the rig's rest no longer matches the scan; moved back, all is well.
bpy.context.view_layer.objects.active = arm
bpy.ops.object.mode_set(mode="EDIT")
eb = arm.data.edit_bones[bone]
old_tail = eb.tail.copy()
eb.tail = old_tail + Vector((0.0, 0.0, 5.0))
bpy.ops.object.mode_set(mode="OBJECT")
out["moved_bone"] = expect_error(lambda: bpy.ops.voxrig.regrow(), ["voxrig:", bone, "moved in edit mode"])
bpy.ops.object.mode_set(mode="EDIT")
arm.data.edit_bones[bone].tail = old_tail
bpy.ops.object.mode_set(mode="OBJECT")
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow() after the bone went back")

# Cycles: frame 5 of the bake, seen by a camera looking at the object's centre.
scene.frame_set(5)
for o in list(scene.objects):
    if o not in (seq,):
        o.hide_render = True
seq.data.materials.append(vol.data.materials[0])
centre = Vector(st.tree.nodes["world"][:, :].mean(axis=0).tolist())
extent = float(max(st.tree.shape) * max(st.tree.spacing))
cam_data = bpy.data.cameras.new("cam")
cam = bpy.data.objects.new("cam", cam_data)
scene.collection.objects.link(cam)
cam.location = centre + Vector((0.0, -2.2 * extent, 0.4 * extent))
cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
cam_data.clip_end = 10 * extent
scene.camera = cam
sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
sun.data.energy = 4.0
sun.rotation_euler = (math.radians(40), math.radians(10), math.radians(30))
scene.collection.objects.link(sun)
render_settings(scene, "CYCLES", 160)
scene.render.filepath = os.path.join(a.out, "cycles.png")
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(scene.render.filepath)
w, h = img.size
px = list(img.pixels)
alpha = [px[4 * i + 3] for i in range(w * h)]
covered = [i for i, v in enumerate(alpha) if v > 0.2]
out["render_covered"] = len(covered) / (w * h)
if covered:
    cx = sum(i % w for i in covered) / len(covered) / w
    cy = sum(i // w for i in covered) / len(covered) / h
    out["render_centre"] = [cx, cy]
check(out["render_covered"] > 0.02, f"the Cycles render shows the object ({out['render_covered']:.3f} of the image)")
check(covered and abs(cx - 0.5) < 0.2 and abs(cy - 0.5) < 0.2, f"the object is where the camera looks: {out.get('render_centre')}")

# EEVEE (under xvfb-run, which gives Blender the OpenGL context EEVEE needs): the same frame.
scene.render.engine = "BLENDER_EEVEE"
scene.eevee.volumetric_tile_size = "2"  # (its samples stay Blender's default, as before)
scene.render.filepath = os.path.join(a.out, "eevee.png")
bpy.ops.render.render(write_still=True)
img = bpy.data.images.load(scene.render.filepath)
px = list(img.pixels)
covered = [i for i in range(w * h) if px[4 * i + 3] > 0.2]
out["eevee_covered"] = len(covered) / (w * h)
check(out["eevee_covered"] > 0.02, f"the EEVEE render shows the object ({out['eevee_covered']:.3f} of the image)")
if covered:
    ex = sum(i % w for i in covered) / len(covered) / w
    ey = sum(i // w for i in covered) / len(covered) / h
    out["eevee_centre"] = [ex, ey]
    check(abs(ex - 0.5) < 0.2 and abs(ey - 0.5) < 0.2, f"EEVEE: the object is where the camera looks: {out['eevee_centre']}")
check(scene.eevee.volumetric_end >= 2 * extent, "import made EEVEE's volumes reach the scan")

# A grey scan: a second grid, 'grey', with the scan's values on exactly the regrown voxels.
if a.grey:
    path, thr = a.grey.rsplit(":", 1)
    check(bpy.ops.voxrig.import_volume(filepath=path, threshold=float(thr)) == {"FINISHED"}, "import a grey scan")
    garm = bpy.context.view_layer.objects.active
    check(garm is not arm and garm.voxrig.grey, "the grey scan's armature is active and knows it is grey")
    gv = garm.voxrig.volume.data
    gv.grids.load()
    out["grey_grids"] = [g.name for g in gv.grids]
    out["grey_vdb"] = os.path.join(a.out, "grey.vdb")
    shutil.copy(bpy.path.abspath(gv.filepath), out["grey_vdb"])
    out["grey_rig_file"] = os.path.join(a.out, "grey_rig.json")
    shutil.copy(garm.voxrig.rig_file, out["grey_rig_file"])

# template=: the humanoid as a Rigify metarig (its bones named for their segments; the rest is
# check_rigify.py's); NONE the geometric rig, a bone per joint.
if a.figure:
    for tpl in ("HUMANOID", "NONE"):
        check(bpy.ops.voxrig.import_volume(filepath=a.figure, template=tpl) == {"FINISHED"}, f"import template={tpl}")
        farm = bpy.context.view_layer.objects.active
        names = {b.name for b in farm.data.bones}
        out["figure_" + tpl.lower() + "_bones"] = sorted(names)
        want = {"spine", "thigh.L", "forearm.R", "spine.006"}
        check(want <= names if tpl == "HUMANOID" else not (want & names) and "root" in names,
              f"template={tpl}: bones {sorted(names)[:8]}")
    bpy.context.view_layer.objects.active = arm

# Saving the .blend file keeps the rig beside it; reopened, the armature regrows from there.
blend = os.path.join(a.out, "saved", "scene.blend")
os.makedirs(os.path.dirname(blend))
bpy.ops.wm.save_as_mainfile(filepath=blend)
kept = os.path.join(a.out, "saved", "voxrig_" + arm.name, "rig.json")
check(os.path.isfile(kept) and arm.voxrig.rig_file == kept, f"the rig is kept beside the .blend file: {arm.voxrig.rig_file}")
arm_name = arm.name
bpy.ops.wm.open_mainfile(filepath=blend)
arm = bpy.data.objects[arm_name]
arm.pose.bones[bone].rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(30))
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow() in the reopened file")
check(os.path.dirname(bpy.path.abspath(arm.voxrig.volume.data.filepath)) == os.path.dirname(kept),
      "the reopened file's volume lives beside it")

finish(out)
