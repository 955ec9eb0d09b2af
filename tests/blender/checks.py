"""What the Blender test scripts share (check_addon.py, check_rigify.py, check_scientific.py):
their arguments after Blender's "--", the add-on installed from its zip as a user does, checks
that are collected rather than raised, and the one RESULT line the shell tests read."""
import json
import sys

import bpy

failures = []


def args(parser):
    """The script's own arguments: those after Blender's "--"."""
    return parser.parse_args(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else [])


def install(zip_path):
    """Installs and enables voxrig_blender from its zip in a fresh, empty scene."""
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="voxrig_blender")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.preferences.addon_enable(module="voxrig_blender")


def render_settings(scene, engine, size, samples=8):
    """A small still with a transparent background, as the tests render: Cycles on the CPU
    without denoising (Debian's is built without OpenImageDenoise), or EEVEE."""
    scene.render.engine = engine
    if engine == "CYCLES":
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.cycles.use_denoising = False
    else:
        scene.eevee.taa_render_samples = samples
        scene.eevee.volumetric_tile_size = "2"
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGBA"


def check(cond, what):
    if not cond:
        failures.append(what)
        print("CHECK FAILED:", what)


def expect_error(fn, words):
    """fn() must fail with a one-line report naming `words`, and Blender must go on."""
    try:
        fn()
    except RuntimeError as e:
        msg = str(e)
        check(all(w in msg for w in words) and "Traceback" not in msg and "\n" not in msg.strip(),
              f"error report {words!r}: {msg!r}")
        return msg
    check(False, f"no error for {words!r}")
    return ""


def finish(out):
    """Prints the RESULT line and exits, non-zero when a check failed."""
    out["failures"] = failures
    print("RESULT " + json.dumps(out))
    sys.exit(1 if failures else 0)
