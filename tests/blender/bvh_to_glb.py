# Run by Blender: blender -b --factory-startup --python bvh_to_glb.py -- IN.bvh OUT.glb
# Blender's own BVH importer reads a clip (its armature, its rest orientations and unit) and its
# glTF exporter writes it as a skinned-armature animation: a glb of another skeleton, as a
# character library ships one.
import sys

# Debian's Blender 3.4 runs on Python 3.11, where its BVH importer's open(path, "rU") fails
# ("invalid mode"), and its glTF add-on uses np.bool, which Debian 12's numpy no longer has.
import builtins

import numpy

_open = builtins.open
builtins.open = lambda file, mode="r", *a, **k: _open(file, mode.replace("U", "") if isinstance(mode, str) else mode, *a, **k)
if not hasattr(numpy, "bool"):
    numpy.bool = bool

import bpy  # noqa: E402

src, dst = sys.argv[sys.argv.index("--") + 1:][:2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=src, global_scale=0.01, update_scene_fps=True, update_scene_duration=True)
bpy.ops.export_scene.gltf(filepath=dst, export_format="GLB", export_animations=True, export_force_sampling=True)
