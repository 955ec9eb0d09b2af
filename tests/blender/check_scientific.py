# Run by Blender: blender -b --factory-startup --python-exit-code 1 --python check_scientific.py -- ARGS
# The add-on on scientific volumes, through its operators as a user drives them: a grey scan's
# transfer function (presets, window, ramp), the preview regrowth while posing, a label map's
# labels (grids, colours from the map's own table, hiding a label), the cut plane (Cycles and
# EEVEE renders from the front with and without it, the plane deleted), and the bad inputs.
# Writes the VDB files it made under --out and prints one JSON line "RESULT {...}"; the shell test
# compares the files with the CLI's.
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
ap.add_argument("--grey", required=True, help="a grey scan and its threshold: PATH:THRESHOLD")
ap.add_argument("--labels", required=True, help="a label map (a colour table beside it)")
ap.add_argument("--many", required=True, help="a grey scan with over 65,535 distinct values")
ap.add_argument("--out", required=True)
a = args(ap)
out = {}
install(a.zip)
import voxrig_blender.live as live  # noqa: E402
import voxrig_blender.shading as shading  # noqa: E402

voxrig = live.voxrig()  # the module the add-on found
import numpy as np  # noqa: E402

scene = bpy.context.scene


def keep(arm, name):
    """Copies the armature's current live VDB into --out as NAME.vdb."""
    src = bpy.path.abspath(arm.voxrig.volume.data.filepath)
    dst = os.path.join(a.out, name + ".vdb")
    shutil.copy(src, dst)
    return dst


def coverage(path):
    """The fraction of the picture's pixels the volume covers (alpha > 0.05)."""
    img = bpy.data.images.load(path, check_existing=False)
    px = np.array(img.pixels[:], dtype=np.float32).reshape(-1, 4)
    bpy.data.images.remove(img)
    return float(np.mean(px[:, 3] > 0.05))


def render(engine, name, arm):
    """A front view (from -y, the patient's front in LPS, looking +y) of the scan, orthographic,
    transparent background: returns the picture's path."""
    s = live.state(arm)
    t = s.tree
    n = np.array(t.shape[::-1], dtype=float)
    centre = np.array(t.origin) + np.array(t.spacing) * (n - 1) / 2
    size = float(max(n * np.array(t.spacing)))
    cam_data = bpy.data.cameras.get("front") or bpy.data.cameras.new("front")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = size * 1.1
    cam_data.clip_end = size * 10
    cam = bpy.data.objects.get("front") or bpy.data.objects.new("front", cam_data)
    if cam.name not in scene.objects:
        scene.collection.objects.link(cam)
    cam.location = (centre[0], centre[1] - 3 * size, centre[2])
    cam.rotation_euler = (math.pi / 2, 0, 0)  # looks along +y, up +z
    scene.camera = cam
    if "sun" not in bpy.data.objects:
        sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
        sun.rotation_euler = (math.radians(60), 0, math.radians(20))
        scene.collection.objects.link(sun)
    render_settings(scene, engine, 96, samples=8 if engine == "CYCLES" else 4)
    scene.eevee.volumetric_end = max(scene.eevee.volumetric_end, size * 10)
    path = os.path.join(a.out, name + ".png")
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path


# ---- a grey scan: the transfer function and the preview ------------------------------------
grey_path, _, thr = a.grey.partition(":")
check(bpy.ops.voxrig.import_volume(filepath=grey_path, threshold=float(thr)) == {"FINISHED"}, "import the grey scan")
arm = bpy.context.view_layer.objects.active
st = arm.voxrig
mat = st.volume.data.materials[0]
nodes = mat.node_tree.nodes
check(all(n in nodes for n in ("voxrig_grey", "voxrig_window", "voxrig_ramp", "voxrig_volume")), "the grey material")
check(nodes["voxrig_grey"].attribute_name == "grey", "the ramp reads the grey grid")
check(st.tf_preset == "PERCENTILE", f"a non-CT scan opens on the percentile window: {st.tf_preset}")
rest = voxrig.read(grey_path).array
rest_mask = live.state(arm).rest_obj.array != 0
p1, p99 = np.percentile(rest[rest_mask], [1, 99])
w = nodes["voxrig_window"]
check(abs(w.inputs["From Min"].default_value - p1) < 1e-3 * max(1, abs(p1)) and
      abs(w.inputs["From Max"].default_value - p99) < 1e-3 * max(1, abs(p99)),
      f"the window is the 1st-99th percentile: {w.inputs['From Min'].default_value}, {w.inputs['From Max'].default_value} vs {p1}, {p99}")
st.tf_preset = "CT_BONE"
check((w.inputs["From Min"].default_value, w.inputs["From Max"].default_value) == (200.0, 1600.0), "the CT bone window")
check(len(nodes["voxrig_ramp"].color_ramp.elements) == len(shading.PRESETS["CT_BONE"][2]), "the CT bone ramp")
st.tf_low, st.tf_high = 120.0, 180.0
check((w.inputs["From Min"].default_value, w.inputs["From Max"].default_value) == (120.0, 180.0), "the window edited")
st.density = 0.25
check(nodes["voxrig_scale"].outputs[0].default_value == 0.25, "the density scale")
st.density = 1.0
out["grey_rig_file"] = os.path.join(a.out, "grey_rig.json")
shutil.copy(st.rig_file, out["grey_rig_file"])

# Turn a bone, preview, then regrow at full resolution: both files for the shell to compare.
kids = [j["name"] for j in live.state(arm).joints if j["parent"] == live.state(arm).joints[0]["name"]]
pb = arm.pose.bones[kids[0]]
pb.rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(35))
st.live = False
check(bpy.ops.voxrig.regrow(preview=True) == {"FINISHED"}, "regrow(preview=True)")
check(st.shown_level == 2, f"the preview is at level 2: {st.shown_level}")
keep(arm, "grey_preview")
st.preview_level = "4"
bpy.ops.voxrig.regrow(preview=True)
keep(arm, "grey_preview4")
out["preview_ms"] = st.preview_ms
st.preview_level = "AUTO"  # every 2nd voxel, or every 4th where the 2nd took over 90 ms
st.preview2_ms = 500.0
bpy.ops.voxrig.regrow(preview=True)
check(st.shown_level == 4, f"auto previews a slow scan at level 4: {st.shown_level}")
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "regrow()")
check(st.shown_level == 1, "regrow() is at full resolution")
out["full_ms"] = st.last_ms
keep(arm, "grey_full")
bpy.ops.voxrig.export_pose(filepath=os.path.join(a.out, "grey_pose.json"))
st.live = True

# The cut plane: a fresh cut through the centre, normal +x, removes about half of the front view.
cover = {}
for engine in ("CYCLES", "BLENDER_EEVEE"):
    cover[engine] = [coverage(render(engine, f"cut_none_{engine.lower()}", arm))]
check(bpy.ops.voxrig.add_cut_plane() == {"FINISHED"}, "add_cut_plane")
plane = st.cut_plane
check(plane is not None and plane.hide_render, "the cut plane exists and does not render itself")
normal = plane.matrix_world.to_3x3() @ Vector((0, 0, 1))
check((normal - Vector((1, 0, 0))).length < 1e-6, f"the cut's normal is +x: {tuple(normal)}")
t = live.state(arm).tree
centre = np.array(t.origin) + np.array(t.spacing) * (np.array(t.shape[::-1]) - 1) / 2
check(np.allclose(np.array(plane.matrix_world.translation), centre, atol=1e-4), "the cut passes through the centre")
for engine in cover:
    cover[engine].append(coverage(render(engine, f"cut_half_{engine.lower()}", arm)))
expect_error(lambda: bpy.ops.voxrig.add_cut_plane(), ["voxrig:", "already"])
# Moved along its normal by a quarter of the scan, the plane keeps more of it; nothing regrew.
counter = st.counter
plane.location.x += 0.25 * float(np.array(t.shape[::-1])[0] * t.spacing[0])
cover["CYCLES"].append(coverage(render("CYCLES", "cut_moved_cycles", arm)))
check(st.counter == counter, "moving the cut regrows nothing")
# The plane deleted (while posing live): the panel says so in one line, the scan is whole again.
bpy.data.objects.remove(plane)
pb.rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(30))
bpy.context.view_layer.update()
check(st.cut_plane is None and "deleted" in st.cut_note and "\n" not in st.cut_note, f"a deleted plane: {st.cut_note!r}")
out["cut_note"] = st.cut_note
check(not nodes["voxrig_cut"].inputs[1].links, "the cut removed from the material")
for engine in cover:
    cover[engine].append(coverage(render(engine, f"cut_deleted_{engine.lower()}", arm)))
out["coverage"] = cover
moved = cover["CYCLES"].pop(2)
check(cover["CYCLES"][1] < moved < cover["CYCLES"][0], f"the moved cut keeps more: {moved} vs {cover['CYCLES']}")
for engine, (whole, half, again) in cover.items():
    check(whole > 0.05, f"{engine}: the scan shows ({whole})")
    check(0.3 < half / whole < 0.7, f"{engine}: a fresh cut halves the front view ({half} of {whole})")
    check(abs(again - whole) < 0.15 * whole, f"{engine}: whole again after the plane is gone ({again} vs {whole})")

# ---- a label map -------------------------------------------------------------------------
for o in list(scene.objects):
    bpy.data.objects.remove(o)
check(bpy.ops.voxrig.import_volume(filepath=a.labels, labels=True) == {"FINISHED"}, "import the label map")
arm = bpy.context.view_layer.objects.active
st = arm.voxrig
check(st.labels and not st.grey, "a label map is carried as labels")
out["label_values"] = [int(i.value) for i in st.label_list]
out["label_names"] = [i.name for i in st.label_list]
out["label_colours"] = [list(i.color) for i in st.label_list]
out["label_table"] = st.label_table
lnodes = st.volume.data.materials[0].node_tree.nodes
check(all(f"voxrig_label_{c}" in lnodes for c in "rgb"), "the label material")
out["labels_rig_file"] = os.path.join(a.out, "labels_rig.json")
shutil.copy(st.rig_file, out["labels_rig_file"])
keep(arm, "labels_rest")
st.label_list[1].show = False  # hidden: its voxels leave the density grid at once
keep(arm, "labels_hidden")
st.label_list[1].show = True
st.label_list[0].color = (0.0, 1.0, 0.0)
keep(arm, "labels_recoloured")
kids = [j["name"] for j in live.state(arm).joints if j["parent"] == live.state(arm).joints[0]["name"]]
arm.pose.bones[kids[0]].rotation_quaternion = Quaternion((0.0, 0.0, 1.0), math.radians(40))
bpy.context.view_layer.update()  # live: background mode regrows at once
keep(arm, "labels_posed")
bpy.ops.voxrig.export_pose(filepath=os.path.join(a.out, "labels_pose.json"))
render("CYCLES", "labels_cycles", arm)

# ---- bad input: one line each, and Blender goes on ---------------------------------------
n_before = len(scene.objects)
out["many_labels"] = expect_error(lambda: bpy.ops.voxrig.import_volume(filepath=a.many, labels=True),
                                  ["voxrig:", "labels=True", "65,535"])
out["labels_and_threshold"] = expect_error(
    lambda: bpy.ops.voxrig.import_volume(filepath=a.labels, labels=True, threshold=1.0), ["voxrig:", "labels=True"])
check(len(scene.objects) == n_before, "nothing created by a refused import")
check(bpy.ops.voxrig.regrow() == {"FINISHED"}, "Blender goes on after the refusals")

finish(out)
