"""voxrig for Blender: a Blender armature poses a scan, and the volume regrows live.

An add-on on the voxrig Python module (the same library as the voxrig command). Import a scan
(any file voxrig reads) and get an Armature whose bones are the scan's rig, named as
``voxrig joints`` names them, and a Volume object holding the object regrown from balls around
the posed skeleton, both in the scan's world frame (LPS, mm; one Blender unit per mm). Pose the
armature by hand, keyframes, IK or constraints and the volume regrows; bake the frame range as a
VDB sequence that Blender plays and renders. ``voxrig blender-addon -o voxrig_blender.zip``
writes this add-on, recording where the built voxrig module is. Blender 4.2+ installs the same
zip as an extension (blender_manifest.toml); Blender 3.x reads bl_info.
"""

bl_info = {
    "name": "voxrig",
    "author": "voxrig",
    "version": (1, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > voxrig; File > Import > Scan, rigged (voxrig)",
    "description": "Pose a voxel scan with an armature: the volume regrows from its skeleton",
    "category": "Animation",
}

if "bpy" in locals():  # re-enabled in the same session: load the edited modules
    import importlib
    importlib.reload(posing)  # noqa: F821
    importlib.reload(shading)  # noqa: F821
    importlib.reload(live)  # noqa: F821
    importlib.reload(ui)  # noqa: F821

import bpy  # noqa: E402,F401

from . import posing  # noqa: E402,F401
from . import shading  # noqa: E402,F401
from . import live  # noqa: E402
from . import ui  # noqa: E402


def register():
    ui.register()


def unregister():
    ui.unregister()
