# Run by bench_blender.sh inside Blender: live regrowth of the voxrig add-on, timed end to end
# (a bone turned -> the depsgraph handler -> pose -> voxrig regrowth -> VDB written -> Blender's
# Volume reloaded), with where the time goes, the preview a drag shows (regrow(preview=True) at
# every 2nd and 4th voxel), and the time Blender then takes to read the voxels. Prints one JSON
# line "BENCH {...}".
import json
import math
import statistics
import sys
import time

import bpy
from mathutils import Quaternion

argv = sys.argv[sys.argv.index("--") + 1:]
zip_path, runs = argv[0], int(argv[1])
cases = [c.split("=", 1) for c in argv[2:]]  # name=path[:threshold]

bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_enable(module="voxrig_blender")
import voxrig_blender.live as live  # noqa: E402

result = {}
for name, spec in cases:
    path, _, thr = spec.partition(":")
    kw = {"threshold": float(thr)} if thr else {}
    t0 = time.perf_counter()
    assert bpy.ops.voxrig.import_volume(filepath=path, **kw) == {"FINISHED"}
    t_import = time.perf_counter() - t0
    arm = bpy.context.view_layer.objects.active
    st = live.state(arm)
    kids = [j["name"] for j in st.joints if j["parent"] == "root"]
    bone = arm.pose.bones[kids[0]]
    arm.voxrig.live_preview = False  # the handler's full regrowth
    total, parts = [], {k: [] for k in ("pose", "regrow", "write")}
    for i in range(runs):
        bone.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(5 + 3 * i))
        t0 = time.perf_counter()
        bpy.context.view_layer.update()  # the handler regrows at once in background mode
        total.append((time.perf_counter() - t0) * 1e3)
        for k in parts:
            parts[k].append(st.timings[k])
    previews = {}
    for level in ("2", "4"):
        arm.voxrig.preview_level = level
        arm.voxrig.live = False
        ms = []
        for i in range(runs):
            bone.rotation_quaternion = Quaternion((1.0, 0.0, 0.0), math.radians(7 + 3 * i))
            t0 = time.perf_counter()
            live.regrow(arm, bpy.context.evaluated_depsgraph_get(), preview=True)
            ms.append((time.perf_counter() - t0) * 1e3)
        previews[level] = {"ms_median": round(statistics.median(ms), 1),
                           "parts_ms_median": {k: round(st.timings[k], 1) for k in ("pose", "regrow", "write")}}
        arm.voxrig.live = True
    # What the viewport and the renderers do next: read every grid's voxels (OpenVDB), timed on a
    # fresh Volume datablock of the last file.
    loads = []
    for i in range(5):
        v = bpy.data.volumes.new(f"probe{i}")
        v.filepath = arm.voxrig.volume.data.filepath
        t0 = time.perf_counter()
        v.grids.load()
        for g in v.grids:
            g.load()
        loads.append((time.perf_counter() - t0) * 1e3)
        bpy.data.volumes.remove(v)
    result[name] = {
        "object_voxels": arm.voxrig.object_voxels, "joints": arm.voxrig.joints, "grey": arm.voxrig.grey,
        "grid": list(st.tree.shape[::-1]), "import_s": round(t_import, 3),
        "live_ms_median": round(statistics.median(total), 1), "live_ms_min": round(min(total), 1),
        "parts_ms_median": {k: round(statistics.median(v), 1) for k, v in parts.items()},
        "preview_half": previews["2"], "preview_quarter": previews["4"],
        "voxel_load_ms_median": round(statistics.median(loads), 1),
    }
print("BENCH " + json.dumps(result))
