# Run by Blender: blender -b --factory-startup --python-exit-code 1 --python check_rig.py -- ARGS
# Imports what voxrig wrote (a VDB sequence, a BVH, a glb) the way a user does and prints one
# JSON line "RESULT {...}" with what Blender sees: frame counts, bone counts, grid names, and the
# world-space rotation of one posed bone at a given frame.
import argparse
import json
import math
import os
import sys

import bpy
import mathutils

# Debian's Blender 3.4 runs on Python 3.11, where its BVH importer's open(path, "rU") fails
# ("invalid mode"): map "rU" to "r" for the importer, nothing else changes.
import builtins

_open = builtins.open


def _open_compat(file, mode="r", *args, **kw):
    return _open(file, mode.replace("U", "") if isinstance(mode, str) else mode, *args, **kw)


builtins.open = _open_compat
# Its glTF add-on uses np.bool, which the numpy in Debian 12 (1.24) no longer has.
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--vdb-dir")
ap.add_argument("--bvh")
ap.add_argument("--glb")
ap.add_argument("--bone")
ap.add_argument("--frame", type=int, default=1)
ap.add_argument("--edit-glb", help="rotate --bone by --edit-angle about world X, keyframe, export here")
ap.add_argument("--edit-angle", type=float, default=45.0)
ap.add_argument("--edit-frames", type=int, default=10)
a = ap.parse_args(argv)
out = {}


def clear():
    bpy.ops.wm.read_factory_settings(use_empty=True)


def armature_objects():
    return [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]


def bone_rotation(arm, name, frame):
    """World-space rotation that takes the bone from rest to its pose at `frame`."""
    bpy.context.scene.frame_set(frame)
    pb = arm.pose.bones[name]
    W = arm.matrix_world
    delta = (W @ pb.matrix) @ (W @ arm.data.bones[name].matrix_local).inverted()
    q = delta.to_quaternion()
    angle = math.degrees(q.angle)
    axis = list(q.axis) if angle > 1e-6 else [0.0, 0.0, 0.0]
    return {"angle": angle, "axis": axis}


def action_frames(obj):
    act = obj.animation_data.action if obj.animation_data else None
    if act is None:
        return 0
    lo, hi = act.frame_range
    return int(round(hi - lo)) + 1


if a.vdb_dir:
    clear()
    files = sorted(f for f in os.listdir(a.vdb_dir) if f.endswith(".vdb"))
    bpy.ops.object.volume_import(filepath=os.path.join(a.vdb_dir, files[0]), directory=a.vdb_dir,
                                 files=[{"name": f} for f in files], use_sequence_detection=True)
    vol = [o for o in bpy.context.scene.objects if o.type == "VOLUME"][0]
    vol.data.grids.load()
    out["vdb"] = {"files": len(files), "is_sequence": bool(vol.data.is_sequence),
                  "frame_duration": vol.data.frame_duration,
                  "grids": [g.name for g in vol.data.grids]}

if a.bvh:
    clear()
    bpy.ops.import_anim.bvh(filepath=a.bvh)
    arm = armature_objects()[0]
    out["bvh"] = {"bones": len(arm.data.bones), "frames": action_frames(arm)}
    if a.bone:
        out["bvh"]["rotation"] = bone_rotation(arm, a.bone, a.frame)

if a.glb:
    clear()
    bpy.ops.import_scene.gltf(filepath=a.glb)
    arm = armature_objects()[0]
    out["glb"] = {"bones": len(arm.data.bones), "frames": action_frames(arm)}
    if a.bone:
        out["glb"]["rotation"] = bone_rotation(arm, a.bone, a.frame)
    if a.edit_glb:
        # An animator's edit: turn the bone about world X over N frames, keyframed, re-exported.
        scene = bpy.context.scene
        if arm.animation_data:
            arm.animation_data.action = None
        pb = arm.pose.bones[a.bone]
        pb.rotation_mode = "QUATERNION"
        for f in range(1, a.edit_frames + 1):
            scene.frame_set(f)
            ang = math.radians(a.edit_angle) * (f - 1) / (a.edit_frames - 1)
            W = arm.matrix_world
            rest = W @ arm.data.bones[a.bone].matrix_local
            turn = mathutils.Matrix.Rotation(ang, 4, "X")
            head = rest.to_translation()
            target = mathutils.Matrix.Translation(head) @ turn @ mathutils.Matrix.Translation(-head) @ rest
            # Parents are at rest in this edit, so the armature-space matrix is enough.
            pb.matrix = W.inverted() @ target
            bpy.context.view_layer.update()
            pb.keyframe_insert("rotation_quaternion", frame=f)
            pb.keyframe_insert("location", frame=f)
        scene.frame_start, scene.frame_end = 1, a.edit_frames
        bpy.ops.export_scene.gltf(filepath=a.edit_glb, export_format="GLB", export_animations=True)
        # What the exported file holds, read back in an empty scene (not the count asked for).
        clear()
        bpy.ops.import_scene.gltf(filepath=a.edit_glb)
        back = armature_objects()[0]
        out["edited"] = {"path": a.edit_glb, "frames": action_frames(back), "bones": len(back.data.bones)}

print("RESULT " + json.dumps(out))
